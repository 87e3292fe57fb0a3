"""Expanding command-line and config-file sweeps into the list of jobs, as Hydra's basic
sweeper does (command line wins over a sweep file for the same key)."""

from __future__ import annotations

import itertools

from .app import _PARSER, compose_config

FLAG_ARGS = {"-m", "--multirun"}


def is_multirun(overrides: list[str], hydra_cfg=None) -> bool:
    if hydra_cfg is not None and str(hydra_cfg.hydra.mode) == "RunMode.MULTIRUN":
        return True
    return any(_PARSER.parse_overrides([o])[0].is_sweep_override() for o in overrides)


def plan_jobs(overrides: list[str]) -> tuple[list[list[str]], object]:
    """Return (one override list per job, composed hydra config of the base)."""
    parsed = _PARSER.parse_overrides(list(overrides))
    base = [o.input_line for o in parsed if not o.is_sweep_override()]
    hcfg = compose_config(base, return_hydra_config=True)
    return expand(hcfg.hydra.sweeper.get("params") or {}, overrides), hcfg


def expand(params: dict, overrides: list[str]) -> list[list[str]]:
    """Cartesian product of the sweep file's ``params`` and the command-line overrides."""
    parsed = _PARSER.parse_overrides(list(overrides))
    cli_keys = {o.get_key_element() for o in parsed}
    lines = [f"{k}={v}" for k, v in params.items() if k not in cli_keys] + list(overrides)
    axes = []
    for o in _PARSER.parse_overrides(lines):
        if o.is_sweep_override():
            key = o.get_key_element()
            axes.append([f"{key}={v}" for v in o.sweep_string_iterator()])
        else:
            axes.append([o.input_line])
    return [list(job) for job in itertools.product(*axes)]
