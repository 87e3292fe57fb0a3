"""A run's ``run.mcap`` written again from its re-run and compared byte for byte.

The writer (:func:`wmr_exp.experiment.io.mcap_writer.write_run_mcap`) gets the re-run's series,
the archived ``config.yaml`` and ``provenance.json``; only the order of the provenance record's
keys is taken from the archived file, found by walking its records (opcode, length) without
decompressing any chunk. Byte equality then covers every message, attachment and metadata record.
"""

from __future__ import annotations

import hashlib
import os
import struct
import tempfile
from pathlib import Path

from ..names import MCAP
from .guard import Unsafe, open_inside, shown

MAGIC = b"\x89MCAP0\r\n"
METADATA = 0x0C
MAX_RECORD = 16 * 2**20  # a metadata record read into memory


def _string(buf: bytes, at: int) -> tuple[str, int]:
    (n,) = struct.unpack_from("<I", buf, at)
    if at + 4 + n > len(buf):
        raise Unsafe("a string runs past its record")
    return buf[at + 4: at + 4 + n].decode("utf-8", "replace"), at + 4 + n


def metadata_keys(fd: int, name: str = "provenance") -> list[str] | None:
    """The keys, in order, of the metadata record ``name`` of the MCAP open as ``fd`` (None if absent)."""
    size = os.fstat(fd).st_size
    with os.fdopen(os.dup(fd), "rb") as fh:
        if fh.read(8) != MAGIC:
            raise Unsafe(f"{MCAP}: not an MCAP file")
        pos = 8
        while pos + 9 <= size:
            fh.seek(pos)
            opcode, length = struct.unpack("<BQ", fh.read(9))
            if pos + 9 + length > size:
                raise Unsafe(f"{MCAP}: a record runs past the end of the file")
            if opcode == METADATA:
                if length > MAX_RECORD:
                    raise Unsafe(f"{MCAP}: a metadata record of {length} bytes")
                body = fh.read(length)
                record, at = _string(body, 0)
                if record == name:
                    (n,) = struct.unpack_from("<I", body, at)
                    at, end, keys = at + 4, at + 4 + n, []
                    while at < min(end, len(body)):
                        key, at = _string(body, at)
                        _, at = _string(body, at)
                        keys.append(key)
                    return keys
            pos += 9 + length
    return None


def _sha(fd: int) -> str:
    h = hashlib.sha256()
    with os.fdopen(os.dup(fd), "rb") as fh:
        fh.seek(0)
        while block := fh.read(1 << 20):
            h.update(block)
    return h.hexdigest()


def check_mcap(root: Path, run_path: str, series: dict, config_yaml: str, prov: dict, log_rate_hz,
               loops: dict | None = None) -> tuple[str, str]:
    """("ok" | "fail", why) for the archived ``run.mcap`` of ``run_path`` against one written from
    the re-run ``series`` (and what its loops log, ``loops``: their topics) with the archived
    config text and provenance."""
    from ..experiment.io.mcap_writer import write_run_mcap

    name = f"{run_path}/{MCAP}"
    try:
        fd = open_inside(root, name)
    except Unsafe as exc:
        return "fail", str(exc)
    try:
        keys = metadata_keys(fd)
        if keys is None or sorted(keys) != sorted(prov):
            return "fail", "its provenance record is not the run's provenance.json"
        with tempfile.TemporaryDirectory(prefix="wmr_exp_verify_mcap_") as tmp:
            out = Path(tmp) / MCAP
            write_run_mcap(out, series, config_yaml=config_yaml, provenance={k: prov[k] for k in keys},
                           log_rate_hz=log_rate_hz, loops=loops)
            again = os.open(out, os.O_RDONLY)
            try:
                same = _sha(again) == _sha(fd)
            finally:
                os.close(again)
    except (Unsafe, struct.error, ValueError, OSError) as exc:
        return "fail", f"cannot be compared ({type(exc).__name__}: {shown(exc, 100)})"
    finally:
        os.close(fd)
    return ("ok", "written again from the re-run: identical") if same else \
        ("fail", "not what the re-run writes (messages, attachments or metadata differ)")
