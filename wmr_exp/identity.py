"""A run's identity: a content hash of its resolved config and of the code that runs it."""

from __future__ import annotations

import functools
import hashlib
import json
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
# config nodes that say how to run, not what to compute
NOT_IDENTITY = ("sweep", "cache")


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 over the package's Python sources (path and bytes), so any edit counts."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        h.update(str(path.relative_to(PACKAGE_DIR)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def run_id(cfg: dict) -> str:
    """16 hex digits identifying (resolved config without sweep/cache nodes, code)."""
    body = {k: v for k, v in cfg.items() if k not in NOT_IDENTITY}
    text = json.dumps(body, sort_keys=True, default=str) + code_hash()
    return hashlib.sha256(text.encode()).hexdigest()[:16]
