"""Unpacking an archive that may be hostile: sizes first, then a bounded, streaming extraction.

Before anything is written, the ZIP's central directory is checked against the verifier's
:class:`~.guard.Limits` (number of members, total unpacked size, the ratio of unpacked to packed
size per member and in all, the free space of the temporary folder) and against the sizes
``archive.json`` states for its data files; an archive that fails is refused in one line.
``MANIFEST.sha256`` and ``archive.json`` are read next (bounded in bytes, and ``archive.json`` in
depth and values before it is parsed); then each member the manifest
lists is streamed to disk in blocks, hashed on the way, and never allowed past its stated size
(zipfile stops at the central directory's size; a CRC mismatch removes the file). A member whose
name is unsafe, clashes with a folder or a file of the same name, or is not in the manifest is
not written, and is reported.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

from .guard import Limits, Unsafe, check_rel, load_json_bounded, shown

CHUNK = 1 << 20
MANIFEST_LINE = re.compile(r"^([0-9a-f]{64})  (.+)$")


class Refused(Exception):
    """The archive is not unpacked at all; ``str()`` is the one-line reason."""


@dataclass
class Unpacked:
    """What extraction found: SHA-256 of each file written, members not written and why, the
    manifest's lines (name -> digest) and its problems."""

    digests: dict[str, str] = field(default_factory=dict)
    bad: dict[str, str] = field(default_factory=dict)
    listed: dict[str, str] = field(default_factory=dict)
    manifest_problems: dict[str, str] = field(default_factory=dict)


def _gib(n: float) -> str:
    return f"{n / 2**30:.2f} GiB" if n >= 2**28 else f"{n / 2**20:.1f} MiB"


def parse_manifest(text: str) -> tuple[dict[str, str], dict[str, str]]:
    """(name -> digest, {"MANIFEST.sha256:LINE": problem})."""
    listed, problems = {}, {}
    for i, line in enumerate(text.splitlines(), 1):
        m = MANIFEST_LINE.match(line)
        if not m:
            problems[f"MANIFEST.sha256:{i}"] = f"malformed line {shown(repr(line), 60)}"
            continue
        if m.group(2) in listed:
            problems[f"MANIFEST.sha256:{i}"] = f"{shown(m.group(2), 80)} listed twice"
        listed[m.group(2)] = m.group(1)
    return listed, problems


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, limit: int) -> bytes:
    if info.file_size > limit:
        raise Refused(f"{shown(info.filename, 60)} states {_gib(info.file_size)}, more than such a file may hold "
                      f"({_gib(limit)})")
    with zf.open(info) as fh:
        return fh.read(limit + 1)[:limit]


def refusal(path: Path, infos: list[zipfile.ZipInfo], limits: Limits, dest: Path) -> str:
    """Why the archive is not unpacked at all ("" when it may be), from the central directory
    alone: no member, ``archive.json`` included, is read before this has passed."""
    if len(infos) > limits.max_entries:
        return f"{len(infos)} members, more than {limits.max_entries}"
    total = sum(i.file_size for i in infos)
    packed = max(Path(path).stat().st_size, 1)
    if total > limits.max_bytes:
        return (f"it would unpack to {_gib(total)}, more than the limit {_gib(limits.max_bytes)} "
                f"(--max-size)")
    for i in infos:
        if i.file_size >= limits.ratio_from and i.file_size > limits.max_ratio * max(i.compress_size, 1):
            return (f"member {shown(i.filename, 60)} would expand {_gib(i.compress_size)} to {_gib(i.file_size)} "
                    f"(ratio {i.file_size / max(i.compress_size, 1):.0f}, more than {limits.max_ratio:g}: --max-ratio)")
    if total >= limits.ratio_from and total > limits.max_ratio * packed:
        return (f"it would expand {_gib(packed)} to {_gib(total)} (ratio {total / packed:.0f}, more than "
                f"{limits.max_ratio:g}: --max-ratio)")
    free = shutil.disk_usage(dest).free
    if total > free:
        return f"it would unpack to {_gib(total)}, and {dest} has {_gib(free)} free (set TMPDIR)"
    return ""


def _size_problem(info: zipfile.ZipInfo, sizes: dict, limits: Limits) -> str:
    stated = sizes.get(info.filename)
    if stated is None:  # a metadata file (or an archive of format 1, which states no sizes: caps only)
        return (f"{_gib(info.file_size)}, and archive.json states no size for it (at most {_gib(limits.max_unlisted)})"
                if sizes and info.file_size > limits.max_unlisted else "")
    if stated != info.file_size:
        return f"its ZIP entry says {info.file_size} bytes, archive.json {shown(stated, 20)}"
    return ""


def _target(dest: Path, name: str) -> Path:
    """Where member ``name`` goes: its folders are made (never through a file or a link)."""
    path = dest
    parts = name.split("/")
    for part in parts[:-1]:
        path = path / part
        if path.is_symlink() or (path.exists() and not path.is_dir()):
            raise Unsafe(f"clashes with a file of the same name ({shown('/'.join(parts[:parts.index(part) + 1]), 60)})")
        path.mkdir(exist_ok=True)
    path = path / parts[-1]
    if path.exists() or path.is_symlink():
        raise Unsafe("clashes with a folder or a file of the same name")
    return path


def _stream(zf: zipfile.ZipFile, info: zipfile.ZipInfo, target: Path) -> str:
    """Write the member to ``target`` (new file, no link followed), returning its SHA-256."""
    h = hashlib.sha256()
    fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC, 0o644)
    try:
        with os.fdopen(fd, "wb") as out, zf.open(info) as src:
            while block := src.read(CHUNK):
                h.update(block)
                out.write(block)
    except BaseException:
        target.unlink(missing_ok=True)
        raise
    return h.hexdigest()


def unpack(path: Path, dest: Path, limits: Limits, manifest: str, index: str) -> Unpacked:
    """Unpack the ZIP at ``path`` into the empty folder ``dest``; raise Refused (one line) when it
    is not unpacked at all. ``manifest`` and ``index`` are the names of MANIFEST.sha256 and
    archive.json."""
    res = Unpacked()
    with zipfile.ZipFile(path) as zf:
        infos = zf.infolist()
        by_name = {i.filename: i for i in infos}
        if manifest not in by_name:
            raise Refused(f"no {manifest}: nothing in it can be checked")
        why = refusal(path, infos, limits, dest)  # from the central directory: before any member is read
        if why:
            raise Refused(why)
        text = _read_member(zf, by_name[manifest], limits.max_text)
        res.listed, res.manifest_problems = parse_manifest(text.decode("utf-8", "replace"))
        sizes = {}
        if index in by_name:
            try:
                doc = load_json_bounded(_read_member(zf, by_name[index], limits.max_text), index,
                                        limits.max_depth, limits.max_json_values)
                stated = doc.get("sizes") if isinstance(doc, dict) else None
                sizes = {k: v for k, v in stated.items() if isinstance(k, str)} if isinstance(stated, dict) else {}
            except Unsafe:
                sizes = {}  # archive.json itself is checked (and reported) after unpacking
        written = 0
        for info in infos:
            name = info.filename
            try:
                check_rel(name)
            except Unsafe as exc:
                res.bad[shown(name, 100)] = f"not unpacked: {exc}"
                continue
            if name.endswith("/"):
                continue
            if name != manifest and name not in res.listed:
                res.bad[name] = "not in MANIFEST.sha256 (an added file; not unpacked)"
                continue
            if name in res.digests or name in res.bad:
                res.bad[name] = "in the ZIP twice (not unpacked again)"
                continue
            problem = _size_problem(info, sizes, limits)
            if problem:
                res.bad[name] = f"not unpacked: {problem}"
                continue
            if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                res.bad[name] = f"not unpacked: compression method {info.compress_type}"
                continue
            written += info.file_size
            if written > limits.max_bytes:  # cannot happen after refusal(); a second line of defence
                raise Refused(f"more than {_gib(limits.max_bytes)} unpacked (--max-size)")
            try:
                res.digests[name] = _stream(zf, info, _target(dest, name))
            except Unsafe as exc:
                res.bad[name] = f"not unpacked: {exc}"
            except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, NotImplementedError) as exc:
                res.bad[name] = f"unreadable in the ZIP ({type(exc).__name__}: {shown(exc, 100)})"
            except OSError as exc:  # writing: the temporary folder is full or gone
                raise Refused(f"cannot unpack into {dest} ({exc.strerror or exc})") from None
    return res
