"""What the report reads besides metrics.parquet, prepared for the worker processes: which runs'
series are read (and at which window ends), and the evidence of the verdicts' extra runs."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from . import series_pass as SP
from .both_running import own_end
from .evidence import Evidence, build as build_evidence


def law_runs(ev: Evidence) -> set[str]:
    """Controllers whose runs need ξ̂ and the Figs. 5-6 facts: the paper's laws."""
    return set(ev.laws["paper"]) | set(ev.laws["deadzone"])


def requests(df: pd.DataFrame, ev: Evidence, windows: dict[str, tuple[float, list[float]]],
             prefix: str = "") -> list[SP.RunRequest]:
    """One request per run that is needed: for a window of the both-running comparisons, or because
    it runs one of the paper's laws. ``prefix``: the run folders' path from the report's root."""
    laws = law_runs(ev)
    plain = set(ev.laws["paper"])   # Figs. 5 and 6 are claims about the paper's law
    out = []
    onset = pd.to_numeric(df["t_onset"], errors="coerce") if "t_onset" in df else pd.Series(math.nan, index=df.index)
    for rd, c, s, st, tf, on in zip(df["run_dir"], df["controller_label"], df["scenario"], df["status"],
                                    df["t_fail"], onset):
        if st == "failed":
            continue
        w = windows.get(rd)
        law = c in laws
        if w is None and not law:
            continue
        h = float(ev.horizon.get(s, math.nan))
        out.append(SP.RunRequest(prefix + rd, st, float(tf), h, w[0] if w else own_end(st, float(tf), h),
                                 list(w[1]) if w else [], law, float(on), c in plain))
    return out


def bounded(reqs: list[SP.RunRequest], limit: int = SP.MAX_RUNS) -> tuple[list[SP.RunRequest], int]:
    """At most ``limit`` requests (the laws' runs first, then in order); how many were left out."""
    if len(reqs) <= limit:
        return reqs, 0
    order = sorted(range(len(reqs)), key=lambda i: (not reqs[i].law, i))
    keep = sorted(order[:limit])
    return [reqs[i] for i in keep], len(reqs) - limit


def companion_evidence(companions: dict) -> dict[str, Evidence]:
    """name -> Evidence of each verdict companion sweep (:mod:`.verdict_runs`)."""
    from .content import controller_configs
    from .setup_tables import scenario_configs

    out = {}
    for name, sw in companions.items():
        out[name] = build_evidence(sw, controller_configs(sw), scenario_configs(sw), {})
    return out


def companion_series(root: Path, evs: dict[str, Evidence], t_transient: float, f_cut: float) -> None:
    """The laws' facts of the companion runs (a handful: read here, in this process)."""
    from .verdict_runs import FOLDER

    for name, ev in evs.items():
        prefix = f"{FOLDER}/{name}/"
        reqs = requests(ev.df, ev, {}, prefix)
        if not reqs:
            continue
        res = SP.run_series_job(str(root), SP.SeriesJob(0, reqs, t_transient, f_cut, ev.onset_window))
        ev.xi = {k[len(prefix):]: v for k, v in res.xi.items()}
        ev.run_facts = {k[len(prefix):]: v for k, v in res.facts.items()}


def f_cut_of(scen_cfgs: dict) -> float:
    any_cfg = next(iter(scen_cfgs.values()), {})
    v = (any_cfg.get("metrics") or {}).get("hf_cutoff_hz", 50.0)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return 50.0
    return v if np.isfinite(v) else 50.0
