"""Expanding command-line and config-file sweeps into the list of jobs, as Hydra's basic
sweeper does (command line wins over a sweep file for the same key)."""

from __future__ import annotations

import itertools

from ..compose import _PARSER, compose_config

def plan_jobs(overrides: list[str]) -> tuple[list[list[str]], object]:
    """Return (one override list per job, composed hydra config of the base)."""
    parsed = _PARSER.parse_overrides(list(overrides))
    base = [o.input_line for o in parsed if not o.is_sweep_override()]
    hcfg = compose_config(base, return_hydra_config=True)
    return expand(sweep_params(hcfg), overrides), hcfg


def sweep_params(hcfg) -> dict:
    from omegaconf import OmegaConf

    params = hcfg.hydra.sweeper.get("params")
    return OmegaConf.to_container(params) if params is not None else {}


def expand(params: dict, overrides: list[str]) -> list[list[str]]:
    """Cartesian product of the sweep file's ``params`` and the command-line overrides."""
    return [list(job) for job in itertools.product(*axes(params, overrides))]


def axes(params: dict, overrides: list[str]) -> list[list[str]]:
    """One list of ``key=value`` lines per override (a single line where it is not a sweep)."""
    parsed = _PARSER.parse_overrides(list(overrides))
    cli_keys = {o.get_key_element() for o in parsed}
    lines = [f"{k}={v}" for k, v in params.items() if k not in cli_keys] + list(overrides)
    out = []
    for o in _PARSER.parse_overrides(lines):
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
