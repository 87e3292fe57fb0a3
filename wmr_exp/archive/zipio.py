"""Deterministic ZIP files, written and checked byte for byte.

``write_zip`` writes the entries sorted by name, with a fixed timestamp (1980-01-01 00:00),
fixed attributes (regular file, 0644), UTF-8 names, no extra fields and no comments; files that
are already compressed (parquet, PNG, PDF, ...) are stored, the rest deflated (zlib level 6,
raw stream) when that is smaller. Given each entry's name, method, CRC and sizes every byte that
is not file data is therefore fixed, and ``container_problems`` checks exactly that: a changed
byte in a header, the central directory, the end record, a gap or trailing bytes is caught
there. A changed byte of stored data is caught by the CRC (when it is unpacked, :mod:`.unpack`)
and the SHA-256 manifest. A deflate stream has bits its decoder ignores (the final-block flag,
the padding of the last byte), so ``payload_problems`` also decodes each stream strictly (it
must end exactly at its last byte), in bounded blocks, and, with the same zlib as the writer's,
deflates the content again and compares byte for byte; with another zlib it says that this
last check was not possible.

Plain ZIP (no ZIP64): at most 65535 entries and 4 GiB; ``write_zip`` refuses more.
"""

from __future__ import annotations

import hashlib
import os
import struct
import zipfile
import zlib
from pathlib import Path
from typing import Callable, Union

from ..experiment.io.run_files import atomic_target

DOS_TIME = 0
DOS_DATE = (0 << 9) | (1 << 5) | 1  # 1980-01-01
FLAGS = 0x800  # names are UTF-8
VERSION = 20
UNIX = 3
EXTERNAL_ATTR = 0o100644 << 16
LEVEL = 6
STORED_SUFFIXES = (".parquet", ".png", ".jpg", ".jpeg", ".webp", ".pdf", ".zip", ".gz", ".zst", ".xz", ".bz2")
ZLIB_VERSION = zlib.ZLIB_RUNTIME_VERSION
LIMIT = 0xFFFFFFFF
Source = Union[bytes, Path, Callable[[], bytes]]


def local_header(name: bytes, method: int, crc: int, csize: int, usize: int) -> bytes:
    return struct.pack("<4s2B4HL2L2H", b"PK\x03\x04", VERSION, 0, FLAGS, method, DOS_TIME, DOS_DATE,
                       crc, csize, usize, len(name), 0) + name


def central_header(name: bytes, method: int, crc: int, csize: int, usize: int, offset: int) -> bytes:
    return struct.pack("<4s4B4HL2L5H2L", b"PK\x01\x02", VERSION, UNIX, VERSION, 0, FLAGS, method, DOS_TIME,
                       DOS_DATE, crc, csize, usize, len(name), 0, 0, 0, 0, EXTERNAL_ATTR, offset) + name


def end_record(count: int, cd_size: int, cd_offset: int) -> bytes:
    return struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, count, count, cd_size, cd_offset, 0)


def deflate(raw: bytes) -> bytes:
    comp = zlib.compressobj(LEVEL, zlib.DEFLATED, -15)
    return comp.compress(raw) + comp.flush()


def check_name(name: str) -> None:
    """Archive names: relative POSIX paths, no '..', no empty parts, no backslashes."""
    parts = name.split("/")
    if (not name or name.startswith("/") or "\\" in name or "\x00" in name
            or any(p in ("", ".", "..") for p in parts)):
        raise ValueError(f"unsafe archive member name: {name!r}")


def _data(source: Source) -> bytes:
    if isinstance(source, bytes):
        return source
    if callable(source):
        return source()
    return Path(source).read_bytes()


def write_zip(path: Path, entries: dict[str, Source], on_entry: Callable[[str, bytes], None] | None = None) -> int:
    """Write ``entries`` (name -> bytes, file path or callable) as a canonical ZIP at ``path``
    (atomically, via a temporary name). ``on_entry(name, data)`` sees each entry's bytes.
    Returns the size in bytes."""
    names = sorted(entries)
    if len(names) > 0xFFFF:
        raise ValueError(f"{len(names)} entries: more than a plain ZIP holds (65535); "
                         "leave out MCAP files or keep only the summary")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    central = []
    offset = 0
    with atomic_target(path) as tmp, open(tmp, "xb") as fh:
        for name in names:
            check_name(name)
            raw = _data(entries[name])
            if on_entry is not None:
                on_entry(name, raw)
            crc = zlib.crc32(raw)
            method, payload = zipfile.ZIP_STORED, raw
            if raw and not name.lower().endswith(STORED_SUFFIXES):
                packed = deflate(raw)
                if len(packed) < len(raw):
                    method, payload = zipfile.ZIP_DEFLATED, packed
            nb = name.encode("utf-8")
            if len(raw) > LIMIT or offset > LIMIT:
                raise ValueError("archive larger than 4 GiB: leave out MCAP files or keep only the summary")
            header = local_header(nb, method, crc, len(payload), len(raw))
            fh.write(header)
            fh.write(payload)
            central.append(central_header(nb, method, crc, len(payload), len(raw), offset))
            offset += len(header) + len(payload)
        cd = b"".join(central)
        if offset + len(cd) > LIMIT:
            raise ValueError("archive larger than 4 GiB: leave out MCAP files or keep only the summary")
        fh.write(cd)
        fh.write(end_record(len(names), len(cd), offset))
        fh.flush()
        os.fsync(fh.fileno())
    return path.stat().st_size


def container_problems(path: Path) -> list[str]:
    """Everything in the ZIP at ``path`` that is not exactly what ``write_zip`` writes,
    apart from the file data itself (checked by CRC and checksums). Empty when canonical."""
    path = Path(path)
    problems: list[str] = []
    try:
        zf = zipfile.ZipFile(path)
    except Exception as exc:  # noqa: BLE001 - zipfile raises many kinds on damaged input
        return [f"not a readable ZIP: {type(exc).__name__}: {exc}"]
    try:
        with zf, open(path, "rb") as fh:
            _walk(zf, fh, problems)
    except Exception as exc:  # noqa: BLE001 - offsets pointing nowhere, ...
        problems.append(f"damaged structure: {type(exc).__name__}: {exc}")
    return problems


def _walk(zf: zipfile.ZipFile, fh, problems: list[str]) -> None:
    """Compare every non-data byte with what write_zip would have written."""
    infos = zf.infolist()
    names = [i.filename for i in infos]
    if names != sorted(set(names)):
        problems.append("entries are not sorted and unique")
    offset = 0
    central = []
    for info in infos:
        nb = info.filename.encode("utf-8")
        if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
            problems.append(f"{info.filename}: compression method {info.compress_type} (not stored or deflated)")
        if info.header_offset != offset:
            problems.append(f"{info.filename}: unexpected bytes before its local header")
            offset = info.header_offset
        expected = local_header(nb, info.compress_type, info.CRC, info.compress_size, info.file_size)
        fh.seek(offset)
        if fh.read(len(expected)) != expected:
            problems.append(f"{info.filename}: local header differs from the canonical one")
        central.append(central_header(nb, info.compress_type, info.CRC, info.compress_size, info.file_size,
                                      info.header_offset))
        offset += len(expected) + info.compress_size
    cd = b"".join(central)
    fh.seek(offset)
    if fh.read(len(cd)) != cd:
        problems.append("central directory differs from the canonical one "
                        "(changed or extra bytes between the last entry and the end record)")
    tail = end_record(len(infos), len(cd), offset)
    rest = fh.read(len(tail) + 1)  # not more: trailing bytes may be gigabytes
    if rest != tail:
        problems.append("end-of-archive record differs from the canonical one (changed, or trailing bytes)")


def payload_problems(path: Path, zlib_version: str, chunk: int = 1 << 20) -> tuple[list[str], str]:
    """Deflated entries checked bit for bit: (problems, note). Each stream must decode to exactly
    its entry, end exactly at its last byte and, when this zlib is ``zlib_version`` (the
    writer's), be what deflating the content gives again; otherwise ``note`` says so. Streamed
    in blocks of ``chunk`` bytes, and no entry is decoded past its stated size: memory stays
    bounded whatever the archive holds."""
    problems: list[str] = []
    same = zlib_version == ZLIB_VERSION
    n = 0
    try:
        with zipfile.ZipFile(path) as zf, open(path, "rb") as fh:
            for info in zf.infolist():
                if info.compress_type != zipfile.ZIP_DEFLATED:
                    continue
                n += 1
                fh.seek(info.header_offset + 30 + len(info.filename.encode("utf-8")))
                problem = _check_stream(fh, info, same, chunk)
                if problem:
                    problems.append(f"{info.filename}: {problem}")
    except Exception as exc:  # noqa: BLE001
        problems.append(f"damaged structure: {type(exc).__name__}: {exc}")
    note = "" if same or not n else (f"{n} deflated entries decoded strictly but not re-deflated byte for byte: "
                                     f"zlib {ZLIB_VERSION} here, {zlib_version or 'unknown'} when packed")
    return problems, note


def _check_stream(fh, info: zipfile.ZipInfo, same: bool, chunk: int) -> str:
    """One deflate stream (``fh`` at its first byte): "" when it is exactly what write_zip writes."""
    d = zlib.decompressobj(-15)
    again = zlib.compressobj(LEVEL, zlib.DEFLATED, -15) if same else None
    raw_hash, again_hash = hashlib.sha256(), hashlib.sha256()
    state = {"crc": 0, "size": 0}

    def take(data: bytes) -> bool:
        state["size"] += len(data)
        if state["size"] > info.file_size:
            return False
        state["crc"] = zlib.crc32(data, state["crc"])
        if again is not None:
            again_hash.update(again.compress(data))
        return True

    left = info.compress_size
    try:
        while left and not d.eof:
            block = fh.read(min(chunk, left))
            if not block:
                return "truncated deflate stream"
            left -= len(block)
            raw_hash.update(block)
            data = d.decompress(block, chunk)
            while True:
                if not take(data):
                    return f"decodes to more than its stated {info.file_size} bytes"
                if not d.unconsumed_tail or d.eof:
                    break
                data = d.decompress(d.unconsumed_tail, chunk)
        if not take(d.flush()):
            return f"decodes to more than its stated {info.file_size} bytes"
    except zlib.error as exc:
        return f"corrupt deflate stream ({exc})"
    if not d.eof or d.unused_data or d.unconsumed_tail or left:
        return "deflate stream does not end exactly at its last byte"
    if state["crc"] != info.CRC or state["size"] != info.file_size:
        return "content does not match its CRC"
    if again is not None:
        again_hash.update(again.flush())
        if again_hash.digest() != raw_hash.digest():
            return "deflate stream differs from the canonical one"
    return ""
