"""A run's identity: a content hash of its resolved config and of the code that runs it."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # wmr_exp/
from ..names import NON_RUN_NODES


# the code that decides what a run computes and writes (not reports, archives, progress)
RUN_CODE = ("core", "experiment/io", "experiment/config.py", "experiment/runner.py", "experiment/identity.py")


def is_run_code(rel: str) -> bool:
    """Whether the package-relative POSIX path ``rel`` is one of the RUN_CODE sources."""
    return any(rel == part or rel.startswith(part + "/") for part in RUN_CODE)


def hash_sources(sources: dict[str, bytes]) -> str:
    """SHA-256 over the RUN_CODE files among ``sources`` (package-relative POSIX path -> bytes),
    in RUN_CODE order and, inside a folder, by path parts; path and bytes of each."""
    order = []
    for part in RUN_CODE:
        if part in sources:
            order.append(part)
        else:
            order += sorted((r for r in sources if r.startswith(part + "/") and r.endswith(".py")),
                            key=lambda r: r.split("/"))
    h = hashlib.sha256()
    for rel in order:
        h.update(rel.encode())
        h.update(sources[rel])
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 over the run-producing sources of this checkout, so any edit there counts."""
    files = {p.relative_to(PACKAGE_DIR).as_posix(): p for p in PACKAGE_DIR.rglob("*.py")}
    return hash_sources({rel: p.read_bytes() for rel, p in files.items() if is_run_code(rel)})


def run_id(cfg: dict, code: str | None = None) -> str:
    """16 hex digits identifying (resolved config without sweep/cache nodes, code); ``code`` is
    a code hash, this checkout's by default (an archive checks a run under its own)."""
    body = {k: v for k, v in cfg.items() if k not in NON_RUN_NODES}
    text = json.dumps(body, sort_keys=True, default=str) + (code_hash() if code is None else code)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
