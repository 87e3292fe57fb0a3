"""One pass over the runs' series: each ``timeseries.parquet`` is read once (only the columns
needed) and everything the report measures on it is computed then:

* the both-running window metrics at every window end the run takes part in (:mod:`.both_running`);
* for the runs of the paper's laws, how ξ̂ moves (:mod:`.robust_rates`) and the velocity and
  torque facts of Figs. 5 and 6 (:func:`.run_facts.run_facts`).

Work is cut into :class:`SeriesJob` chunks, run in the report's worker processes beside the
figures (:mod:`.jobs`). A run folder reached through a symlink is read once for all its names.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

BASE_COLUMNS = ("t", "x_e", "y_e", "tau_1", "tau_2")
LAW_COLUMNS = ("v", "omega", "v_c", "omega_c", "xi_0", "xi_1", "xi_2")
MAX_RUNS = 3000      # series read at most (the rest of a larger sweep is not compared while both run)
CHUNK = 40


@dataclass
class RunRequest:
    run_dir: str
    status: str
    t_fail: float
    horizon: float
    own_end: float                        # the end of its usable part (both_running.own_end)
    ends: list[float] = field(default_factory=list)
    law: bool = False                     # a run of the paper's laws: also how ξ̂ moves
    onset: float = math.nan
    facts: bool = False                   # a run of the paper's law (22): also Figs. 5 and 6's numbers


@dataclass
class SeriesJob:
    index: int
    runs: list[RunRequest]
    t_transient: float
    f_cut: float = 50.0
    onset_window: float = 5.0

    def run(self, root: str) -> "SeriesResult":
        return run_series_job(root, self)


@dataclass
class SeriesResult:
    windows: dict[str, dict[float, np.ndarray]] = field(default_factory=dict)   # run -> end -> values
    xi: dict[str, dict] = field(default_factory=dict)                           # run -> robust_rates.xi_motion
    facts: dict[str, dict] = field(default_factory=dict)                        # run -> run_facts.run_facts
    problems: list[dict] = field(default_factory=list)


def read_columns(root: Path, run_dir: str, columns) -> tuple[dict[str, np.ndarray] | None, str]:
    """The columns of a run's series that exist, as float64, read bounded as
    :func:`.load.read_series` reads them; or None and why (its reasons)."""
    from .load import SeriesError, read_series_table

    try:
        table = read_series_table(root, run_dir, columns)
    except SeriesError as exc:
        return None, exc.reason
    return {c: table.column(c).to_numpy().astype(np.float64, copy=False) for c in table.column_names}, ""


def run_series_job(root: str, job: SeriesJob) -> SeriesResult:
    from ..names import TIMESERIES
    from .both_running import window_values
    from .robust_rates import measured_end, xi_motion

    out = SeriesResult()
    for r in job.runs:
        cols = BASE_COLUMNS + (LAW_COLUMNS if r.law else ())
        data, why = read_columns(Path(root), r.run_dir, cols)
        if data is None:
            out.problems.append({"run_dir": r.run_dir, "file": f"{r.run_dir}/{TIMESERIES}", "reason": why})
            continue
        t = data["t"]
        dt = float(np.median(np.diff(t[:1000]))) if t.size > 2 else 1e-3   # the control period
        if r.ends and all(c in data for c in BASE_COLUMNS):
            e = np.hypot(data["x_e"], data["y_e"])
            tau = np.column_stack([data["tau_1"], data["tau_2"]])
            vals = window_values(t, e, tau, job.t_transient, r.ends, r.own_end, dt, job.f_cut)
            out.windows[r.run_dir] = {float(end): vals[i] for i, end in enumerate(r.ends)}
        if r.law and all(f"xi_{i}" in data for i in range(3)):
            xi = np.column_stack([data[f"xi_{i}"] for i in range(3)])
            end = measured_end(r.status, r.t_fail, r.horizon)
            out.xi[r.run_dir] = xi_motion(t, xi, end, [r.onset], job.onset_window)
            if r.facts:
                out.facts[r.run_dir] = law_facts(data, r, job.t_transient)
    return out


def law_facts(data: dict[str, np.ndarray], r: RunRequest, t_transient: float) -> dict:
    """Figs. 5 and 6's numbers on the measured part of the run (up to MARGIN before a failure)."""
    import pandas as pd

    from .robust_rates import measured_end
    from .run_facts import run_facts
    from .scenario_figs import Run

    end = measured_end(r.status, r.t_fail, r.horizon)
    t = data["t"]
    keep = t < end if math.isfinite(end) else np.ones(t.size, bool)
    if keep.sum() < 2:   # failed within the first MARGIN: nothing to measure
        return {"t_end": float(end), "status": r.status}
    cols = {k: v[keep] for k, v in data.items()}
    for c in ("s_1", "s_2", "d_1", "d_2", "d_hat", "x", "y", "x_ref", "y_ref", "theta_e"):
        cols.setdefault(c, np.zeros(int(keep.sum())))
    return run_facts(Run("", 0, pd.DataFrame(cols), r.status, r.t_fail), t_transient)


def dedupe(root: Path, runs: list[RunRequest]) -> tuple[list[RunRequest], dict[str, str]]:
    """Runs whose folders resolve to the same place are read once: (the requests to read, alias -> read)."""
    seen: dict[str, RunRequest] = {}
    alias: dict[str, str] = {}
    for r in runs:
        real = os.path.realpath(root / r.run_dir)
        if real in seen:
            first = seen[real]
            first.ends = sorted(set(first.ends) | set(r.ends))
            first.own_end = max(first.own_end, r.own_end)
            first.law |= r.law
            first.facts |= r.facts
            alias[r.run_dir] = first.run_dir
        else:
            seen[real] = r
    return list(seen.values()), alias


def chunks(runs: list[RunRequest], t_transient: float, f_cut: float, onset_window: float,
           size: int = CHUNK) -> list[SeriesJob]:
    return [SeriesJob(i, runs[k:k + size], t_transient, f_cut, onset_window)
            for i, k in enumerate(range(0, len(runs), size))]


def merge(results: list[SeriesResult], alias: dict[str, str]) -> SeriesResult:
    out = SeriesResult()
    for res in results:
        out.windows.update(res.windows)
        out.xi.update(res.xi)
        out.facts.update(res.facts)
        out.problems += res.problems
    for name, real in alias.items():
        for d in (out.windows, out.xi, out.facts):
            if real in d:
                d[name] = d[real]
    return out
