"""The one source hasher: SHA-256 over named byte strings, for every code and config identity
(a run's code hash, the engines' cache keys, a loop's sources, the pipeline's fingerprints).

Each part is hashed as its name, NUL, its length (8 bytes, little-endian) and its bytes, so
no two different lists of parts give the same stream."""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Iterable


def digest(parts: Iterable[tuple[str, bytes]]) -> str:
    """SHA-256 hex digest over ``(name, data)`` parts, in the order given."""
    h = hashlib.sha256()
    for name, data in parts:
        h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


def digest_files(files: Iterable[tuple[str, Path]]) -> str:
    """:func:`digest` over ``(name, path)`` pairs, each file's bytes read in the order given."""
    return digest((name, Path(path).read_bytes()) for name, path in files)


def digest_text(*texts: str) -> str:
    """:func:`digest` over text parts (named by position)."""
    return digest((str(i), t.encode()) for i, t in enumerate(texts))


def tree_files(roots: Iterable[Path], base: Path) -> list[tuple[str, Path]]:
    """``(path relative to base, path)`` of every file under each root (or the root itself,
    if a file), sorted within a root; ``__pycache__`` and ``*.pyc`` left out."""
    out = []
    for root in map(Path, roots):
        files = sorted(p for p in root.rglob("*") if p.is_file()) if root.is_dir() else [root] if root.is_file() else []
        out += [(p.relative_to(base).as_posix(), p) for p in files if "__pycache__" not in p.parts and p.suffix != ".pyc"]
    return out
