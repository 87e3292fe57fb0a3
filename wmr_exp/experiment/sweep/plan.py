"""Expanding command-line and config-file sweeps into the list of jobs, as Hydra's basic
sweeper does (command line wins over a sweep file for the same key)."""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from pathlib import Path

from omegaconf import ListConfig, OmegaConf, open_dict, read_write

from ...names import is_non_run_key
from ..compose import compose_config, parse_overrides

ADHOC_NAME_CHARS = 80  # readable part of a default sweep folder's name

def plan_jobs(overrides: list[str]) -> tuple[list[list[str]], object]:
    """Return (one override list per job, composed hydra config of the base)."""
    parsed = parse_overrides(overrides)
    base = [o.input_line for o in parsed if not o.is_sweep_override()]
    hcfg = compose_config(base, return_hydra_config=True)
    with read_write(hcfg.hydra), open_dict(hcfg.hydra):  # as Hydra's launcher sees them (the sweep folder's name)
        hcfg.hydra.overrides.task = [o.input_line for o in parsed if not o.is_hydra_override()]
    return expand(sweep_params(hcfg), overrides), hcfg


def as_lines(overrides) -> list[str]:
    """Hydra's recorded overrides (``hydra.overrides.task``) as plain strings: a ``${...}`` in a
    value is kept as written, not resolved (it may not resolve here)."""
    if isinstance(overrides, ListConfig):
        overrides = OmegaConf.to_container(overrides, resolve=False)
    return [str(o) for o in overrides]


def adhoc_sweep_name(task_overrides) -> str:
    """The folder name of a sweep that sets no ``hydra.sweep.dir``: its run overrides, sorted,
    made safe for a file name and cut to ADHOC_NAME_CHARS, then 8 hex digits of their hash.
    The same command (in any order of its overrides) resumes the same folder."""
    runs = sorted(o for o in as_lines(task_overrides) if not is_non_run_key(o.partition("=")[0]))
    readable = re.sub(r"[^A-Za-z0-9._,=+\-\[\]]+", "~", "_".join(runs)).strip("._~")[:ADHOC_NAME_CHARS]
    digest = hashlib.sha256(json.dumps(runs).encode()).hexdigest()[:8]
    return f"{readable or 'default'}-{digest}"


def sweep_params(hcfg) -> dict:
    from omegaconf import OmegaConf

    params = hcfg.hydra.sweeper.get("params")
    return OmegaConf.to_container(params) if params is not None else {}


def expand(params: dict, overrides: list[str]) -> list[list[str]]:
    """Cartesian product of the sweep file's ``params`` and the command-line overrides."""
    return [list(job) for job in itertools.product(*axes(params, overrides))]


def axes(params: dict, overrides: list[str]) -> list[list[str]]:
    """One list of ``key=value`` lines per override (a single line where it is not a sweep)."""
    parsed = parse_overrides(overrides)
    cli_keys = {o.get_key_element() for o in parsed}
    lines = [f"{k}={v}" for k, v in params.items() if k not in cli_keys] + list(overrides)
    out = []
    for o in parse_overrides(lines):
        if o.is_sweep_override():
            key = o.get_key_element()
            out.append([f"{key}={v}" for v in o.sweep_string_iterator()])
        else:
            out.append([o.input_line])
    return out


def validation_jobs(params: dict, overrides: list[str], limit: int = 64) -> list[list[str]]:
    """The jobs to validate up front: all of them up to ``limit``; beyond, every value of
    every axis once (the other axes at their first value). A job that still fails its
    validation is recorded as a failed run with the same message."""
    ax = axes(params, overrides)
    total = 1
    for a in ax:
        total *= len(a)
    if total <= limit:
        return [list(job) for job in itertools.product(*ax)]
    firsts = [a[0] for a in ax]
    jobs = [firsts]
    for i, a in enumerate(ax):
        for value in a[1:]:
            jobs.append(firsts[:i] + [value] + firsts[i + 1:])
    return jobs


def job_config_overrides(job: list[str]) -> list[str]:
    """A job's overrides without the hydra.* ones, which do not change its config, but for
    hydra.searchpath, which says where its config groups are found (e.g. a loop of one's own)."""
    return [o for o in job if not o.lstrip("+~").startswith("hydra") or o.lstrip("+~").startswith("hydra.searchpath")]


NAME_MAX = 255  # bytes of one file name (Linux, macOS, Windows)


def check_job_folders(jobs: list[list[str]], hcfg) -> None:
    """Every job's run folder must be a real folder inside the sweep folder: no value with a
    ``..`` part (``a=../../x`` would put its run outside) and no folder name longer than a file
    system allows. Raise ConfigError for the first job that breaks either."""
    from ..config import ConfigError

    sep = hcfg.hydra.job.config.override_dirname
    exclude = list(sep.exclude_keys)
    sweep = OmegaConf.to_container(hcfg.hydra.sweep, resolve=False)
    sweep_dir = Path(str(hcfg.hydra.sweep.dir)) if sweep.get("subdir") == "${hydra.job.override_dirname}" else None
    seen = set()
    for job in jobs:
        for line in job:
            if line in seen:
                continue
            seen.add(line)
            key, _, value = line.partition("=")
            if ".." in re.split(r"[/\\]", value):
                raise ConfigError(key, value, "a '..' in a swept value would put its run folder outside the sweep "
                                              "folder; give an absolute path instead")
        # Hydra's override_dirname (config_loader_impl.get_overrides_dirname), without parsing each job again
        keys = [(line.partition("=")[0].lstrip("+~"), line) for line in job]
        lines = sorted(line for k, line in keys if k not in exclude and k != "hydra"
                       and not k.startswith(("hydra.", "hydra/")))
        name = sep.item_sep.join(lines).replace("=", sep.kv_sep)
        longest = max(name.split("/"), key=lambda part: len(part.encode()))
        if len(longest.encode()) > NAME_MAX:
            raise ConfigError("overrides", " ".join(job), f"the run folder's name would be {len(longest.encode())} "
                                                         f"bytes, more than a file system allows ({NAME_MAX}): "
                                                         "shorten the values")
        if sweep_dir is not None and (sweep_dir / name).exists() and not (sweep_dir / name).is_dir():
            raise ConfigError("overrides", " ".join(job), f"its run folder {sweep_dir / name} exists and is not a "
                                                         "folder: move it away")
