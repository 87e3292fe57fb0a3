"""A run's identity: a content hash of its resolved config and of the code that runs it."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
# config nodes that say how to run, not what to compute
NOT_IDENTITY = ("sweep", "cache")


# the code that decides what a run computes and writes (not reports, archives, progress)
RUN_CODE = ("core", "io", "config.py", "app.py", "identity.py")


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 over the run-producing sources (path and bytes), so any edit there counts."""
    h = hashlib.sha256()
    files = []
    for part in RUN_CODE:
        p = PACKAGE_DIR / part
        files += sorted(p.rglob("*.py")) if p.is_dir() else [p]
    for path in files:
        h.update(str(path.relative_to(PACKAGE_DIR)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def run_id(cfg: dict) -> str:
    """16 hex digits identifying (resolved config without sweep/cache nodes, code)."""
    body = {k: v for k, v in cfg.items() if k not in NOT_IDENTITY}
    text = json.dumps(body, sort_keys=True, default=str) + code_hash()
    return hashlib.sha256(text.encode()).hexdigest()[:16]
