"""A run's identity: a content hash of its resolved config and of the code that runs it."""

from __future__ import annotations

import functools
import json
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]  # wmr_exp/
from ..hashing import digest, digest_text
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
    return digest((rel, sources[rel]) for rel in order)


@functools.lru_cache(maxsize=1)
def code_hash() -> str:
    """SHA-256 over the run-producing sources of this checkout, so any edit there counts."""
    files = {p.relative_to(PACKAGE_DIR).as_posix(): p for p in PACKAGE_DIR.rglob("*.py")}
    return hash_sources({rel: p.read_bytes() for rel, p in files.items() if is_run_code(rel)})


def external_loops(cfg: dict) -> list:
    """The loops from outside wmr_exp that ``cfg`` selects (importing their modules); a loop
    that cannot be found is left out (validation reports it)."""
    from ..core.controllers.registry import LoopError, find, is_builtin

    ctrl = cfg.get("controller") if isinstance(cfg, dict) else None
    loops = []
    for part in ("outer", "inner"):
        node = ctrl.get(part) if isinstance(ctrl, dict) else None
        if isinstance(node, dict):
            try:
                loop = find(part, node.get("kind"), node.get("module"))
            except LoopError:
                continue
            if not is_builtin(loop):
                loops.append(loop)
    return loops


def run_code_hash(cfg: dict, base: str | None = None) -> str:
    """The hash of the code a run of ``cfg`` runs: :func:`code_hash` (or ``base``: an archive's
    source, hashed by its verifier), combined with the sources of the loops from outside wmr_exp
    it selects (so an edit there counts too)."""
    from ..core.controllers.registry import loop_source_hash

    base = code_hash() if base is None else base
    loops = external_loops(cfg)
    if not loops:
        return base
    return digest_text(base, *(f"{lp.module}\0{loop_source_hash(lp)}" for lp in loops))


def installed_loops_hash() -> str:
    """sha256 over the sources of every loop installed from outside wmr_exp (entry points), for
    fingerprints that cannot tell which loops a combination selects ("" when there are none)."""
    from ..core.controllers.registry import all_loops, is_builtin, loop_source_hash

    loops = [lp for lp in all_loops() if not is_builtin(lp)]
    return digest_text(*(f"{lp.part}\0{lp.name}\0{lp.module}\0{loop_source_hash(lp)}" for lp in loops)) if loops else ""


def external_loop_provenance(cfg: dict) -> dict[str, str]:
    """Provenance of the loops from outside wmr_exp ``cfg`` selects: loop_outer / loop_inner =
    "NAME (MODULE, sha256 HASH of its package's sources)"."""
    from ..core.controllers.registry import loop_source_hash

    return {f"loop_{lp.part}": f"{lp.name} ({lp.module}, sha256 {loop_source_hash(lp)})" for lp in external_loops(cfg)}


def run_id(cfg: dict, code: str | None = None) -> str:
    """16 hex digits identifying (resolved config without sweep/cache nodes, code); ``code`` is
    a code hash, :func:`run_code_hash` of this checkout by default (an archive checks a run
    under its own)."""
    body = {k: v for k, v in cfg.items() if k not in NON_RUN_NODES}
    return digest_text(json.dumps(body, sort_keys=True, default=str), run_code_hash(cfg) if code is None else code)[:16]
