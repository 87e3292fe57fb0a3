"""What ``--verify`` trusts: its own tolerances and limits, never the archive's.

An archive may come from a stranger, so everything in it is data to check, not an instruction:
the tolerances and limits are the verifier's (command-line flags, defaults here), every path
read from the archive must name a regular file or folder inside the unpacked tree (no absolute
path, no ``..``, no symbolic link on the way), every file is read with a size cap, and any text
from the archive is printed on one line, cut short, with control characters escaped.
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass
from pathlib import Path

# what a re-run is compared with when the code or the environment differs (README of the archive)
TOLERANCES = {
    "series_float32": {"rtol": 1e-6, "atol": 1e-9},
    "series_float64": {"rtol": 1e-9, "atol": 1e-12},
    "metrics": {"rtol": 1e-6, "atol": 1e-9},
}
SHOWN = 120  # characters of archive text a line quotes


@dataclass(frozen=True)
class Limits:
    """Caps on what unpacking and checking an archive may use (the verifier's, see --max-size)."""

    max_bytes: int = 8 * 2**30       # total unpacked size
    max_ratio: float = 100.0         # unpacked / packed size, per member of at least ratio_from bytes and in all
    ratio_from: int = 2**20          # smaller members are not held to max_ratio
    max_entries: int = 0xFFFF        # a plain ZIP holds no more
    max_unlisted: int = 64 * 2**20   # a member whose size archive.json does not state (its metadata files)
    max_text: int = 64 * 2**20       # a JSON or YAML file read into memory
    max_rows: int = 10_000_000       # rows of a parquet file read into memory


class Unsafe(ValueError):
    """A path or a file the verifier will not read; ``str()`` says why, in one line."""


def shown(text, limit: int = SHOWN) -> str:
    """``text`` as one printable line of at most ``limit`` characters (escapes, no terminal codes)."""
    text = str(text)
    out = "".join(c if c.isprintable() else repr(c)[1:-1] for c in text[: limit * 2])
    return out if len(out) <= limit and len(text) <= limit * 2 else out[: limit - 1] + "…"


def check_rel(name) -> str:
    """``name`` if it is a relative POSIX path with no empty, ``.`` or ``..`` part; else Unsafe."""
    if not isinstance(name, str):
        raise Unsafe(f"not a path: {shown(repr(name), 60)}")
    parts = name.split("/")
    if (not name or name.startswith("/") or "\\" in name or "\x00" in name
            or any(p in ("", ".", "..") for p in parts)):
        raise Unsafe(f"unsafe path {shown(repr(name), 80)} (absolute, '..', or empty parts)")
    return name


def inside(root: Path, name, kind: str = "any") -> Path:
    """``root / name`` after checking that ``name`` is a safe relative path, that no part of it is
    a symbolic link and that it exists as ``kind`` ("file", "dir" or "any"); else Unsafe."""
    check_rel(name)
    path = Path(root)
    for part in name.split("/"):
        path = path / part
        try:
            st = os.lstat(path)
        except OSError:
            raise Unsafe(f"{shown(name, 80)}: missing") from None
        if stat.S_ISLNK(st.st_mode):
            raise Unsafe(f"{shown(name, 80)}: a symbolic link (not followed)")
    if kind == "file" and not stat.S_ISREG(st.st_mode):
        raise Unsafe(f"{shown(name, 80)}: not a regular file")
    if kind == "dir" and not stat.S_ISDIR(st.st_mode):
        raise Unsafe(f"{shown(name, 80)}: not a folder")
    return path


def read_bounded(path: Path, limit: int) -> bytes:
    """The bytes of the regular file ``path`` (not through a symbolic link), at most ``limit``."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_CLOEXEC | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise Unsafe(f"{Path(path).name}: cannot be read ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise Unsafe(f"{Path(path).name}: not a regular file")
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise Unsafe(f"{Path(path).name}: larger than {limit / 2**20:.0f} MiB (the limit for such a file)")
    return data


def load_json(path: Path, limit: int):
    """(the JSON value, "") or (None, why it cannot be read)."""
    try:
        return json.loads(read_bounded(path, limit)), ""
    except Unsafe as exc:
        return None, str(exc)
    except (ValueError, RecursionError) as exc:
        return None, f"not valid JSON ({shown(exc, 80)})"
