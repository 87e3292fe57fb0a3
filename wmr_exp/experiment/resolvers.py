"""The OmegaConf resolvers conf/ uses (``${wmr_conf:}``, ``${wmr_sweep_name:...}``, ...).

OmegaConf keeps resolvers in one registry per process; :func:`register` adds wmr_exp's once.
"""

from __future__ import annotations

import json
import re
from omegaconf import ListConfig, OmegaConf

from ..hashing import digest_text
from ..names import is_non_run_key, non_run_override_keys
from ..paths import CONF_DIR

ADHOC_NAME_CHARS = 80  # readable part of a default sweep folder's name


def as_lines(overrides) -> list[str]:
    """Hydra's recorded overrides (``hydra.overrides.task``) as plain strings, ``${...}`` kept."""
    if isinstance(overrides, ListConfig):
        overrides = OmegaConf.to_container(overrides, resolve=False)
    return [str(o) for o in overrides]


def adhoc_sweep_name(task_overrides) -> str:
    """The folder name of a sweep that sets no ``hydra.sweep.dir``: its run overrides, sorted,
    made safe for a file name and cut to ADHOC_NAME_CHARS, then 8 hex digits of their hash.
    The same command (in any order of its overrides) resumes the same folder."""
    runs = sorted(o for o in as_lines(task_overrides) if not is_non_run_key(o.partition("=")[0]))
    readable = re.sub(r"[^A-Za-z0-9._,=+\-\[\]]+", "~", "_".join(runs)).strip("._~")[:ADHOC_NAME_CHARS]
    return f"{readable or 'default'}-{digest_text(json.dumps(runs))[:8]}"


def _with_tuned(presets) -> str:
    """conf/controllers/tuned.yaml: "a,b" -> "a,tuned/a,b,tuned/b"."""
    return ",".join(f"{p},tuned/{p}" for p in (x.strip() for x in str(presets).split(",")) if p)


def _loops(part) -> str:
    """conf/sweep/factorial.yaml: every registered outer or inner loop."""
    from ..core.controllers.registry import available

    return ",".join(available(str(part)))


RESOLVERS = {
    "wmr_conf": (lambda: str(CONF_DIR), False),           # the conf/ folder (data files beside the configs)
    "wmr_non_run_keys": (non_run_override_keys, False),   # hydra.job.config.override_dirname.exclude_keys
    "wmr_with_tuned": (_with_tuned, False),
    "wmr_loops": (_loops, False),
    # the default sweep folder's name; cached under the argument's text, so a job, whose own
    # overrides differ, gets the launcher's
    "wmr_sweep_name": (adhoc_sweep_name, True),
}


def register() -> None:
    """Register every resolver of :data:`RESOLVERS` not registered yet."""
    for name, (fn, cache) in RESOLVERS.items():
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn, use_cache=cache)
