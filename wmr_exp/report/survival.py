"""Failure as time to event (SPEC §6.3): Kaplan–Meier curves, median time to failure, log-rank tests.

A run that diverged or was lost is an event at ``t_diverge`` (for a lost run, the loss onset);
a run that kept tracking is censored at its horizon; a run that failed with an error is left out.
Per controller × scenario:

* the Kaplan–Meier estimate of the share still tracking, ``S(t)``, with its pointwise 95 % CI
  (``scipy.stats.ecdf`` on ``scipy.stats.CensoredData``, the CI on the log-log scale);
* the median time to failure, the first ``t`` with ``S(t) <= 1/2`` ("not reached" when S stays
  above it), and its CI from the pointwise one (Brookmeyer & Crowley): from the first ``t`` whose
  lower limit is ``<= 1/2`` to the first whose upper limit is;
* log-rank tests (``scipy.stats.logrank``, two-sided) of the reference against each other
  controller within each scenario, Holm-corrected over that family.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

from .signed_rank import SIGNIFICANCE, holm

FAILED = ("diverged", "lost")
CI_METHOD = "log-log"


@dataclass
class Curve:
    """One controller in one scenario."""

    controller: str
    scenario: str
    n: int = 0
    events: int = 0
    horizon: float = math.nan
    t: np.ndarray = field(default_factory=lambda: np.array([]))      # step times
    s: np.ndarray = field(default_factory=lambda: np.array([]))      # S(t) from each step on
    lo: np.ndarray = field(default_factory=lambda: np.array([]))
    hi: np.ndarray = field(default_factory=lambda: np.array([]))
    median: float = math.inf     # inf: not reached within the horizon
    median_lo: float = math.nan
    median_hi: float = math.inf

    def text(self, short: bool = False) -> str:
        """'61 of 70 fail, median 32.7 s [30.1, 35.2]' / 'none of 14 fails' (short: '61 of 70, median ...')."""
        from .content import fmt

        if not self.events:
            return f"0 of {self.n}" if short else f"none of {self.n} fails"
        out = f"{self.events} of {self.n}" + ("" if short else " fail")
        if math.isfinite(self.median):
            hi = fmt(self.median_hi, 3) if math.isfinite(self.median_hi) else "∞"
            lo = fmt(self.median_lo, 3) if math.isfinite(self.median_lo) else "?"
            out += f", median {fmt(self.median, 3)} s [{lo}, {hi}]"
        else:
            out += f", median > {fmt(self.horizon, 3)} s" if short else f", median not reached by {fmt(self.horizon, 3)} s"
        return out


def censored(times, events) -> stats.CensoredData:
    t = np.asarray(times, dtype=float)
    e = np.asarray(events, dtype=bool)
    return stats.CensoredData(uncensored=t[e], right=t[~e])


def first_at_or_below(t: np.ndarray, s: np.ndarray, level: float = 0.5) -> float:
    hit = np.flatnonzero(s <= level + 1e-12)
    return float(t[hit[0]]) if hit.size else math.inf


def kaplan_meier(times, events, controller: str = "", scenario: str = "", horizon: float = math.nan) -> Curve:
    """The KM curve of runs ending at ``times`` (``events``: True = failed there, False = censored)."""
    times = np.asarray(times, dtype=float)
    events = np.asarray(events, dtype=bool)
    c = Curve(controller, scenario, n=int(times.size), events=int(events.sum()), horizon=horizon)
    if not times.size:
        return c
    res = stats.ecdf(censored(times, events))
    c.t, c.s = res.sf.quantiles, res.sf.probabilities
    if c.events:
        with warnings.catch_warnings():   # undefined where S = 0 or 1: bounded to [0, 1] below
            warnings.simplefilter("ignore", RuntimeWarning)
            ci = res.sf.confidence_interval(0.95, method=CI_METHOD)
        c.lo = np.nan_to_num(ci.low.probabilities, nan=0.0)
        c.hi = np.nan_to_num(ci.high.probabilities, nan=1.0)
        c.median = first_at_or_below(c.t, c.s)
        c.median_lo = first_at_or_below(c.t, c.lo)
        c.median_hi = first_at_or_below(c.t, c.hi)
    else:
        c.lo, c.hi = np.ones_like(c.s), np.ones_like(c.s)
    return c


@dataclass
class LogRank:
    scenario: str
    controller: str
    reference: str
    z: float = math.nan        # scipy's signed statistic: < 0 when the controller fails less than expected
    p: float = math.nan
    p_holm: float = math.nan
    note: str = ""

    @property
    def significant(self) -> bool:
        return math.isfinite(self.p_holm) and self.p_holm < SIGNIFICANCE


def logrank(x: tuple, y: tuple) -> tuple[float, float]:
    """(z, p) of the two-sided log-rank test of x = (times, events) against y; NaN without any event."""
    if not (np.any(x[1]) or np.any(y[1])):
        return math.nan, math.nan
    with np.errstate(invalid="ignore", divide="ignore"):   # no variance (the same event times in both): NaN
        res = stats.logrank(censored(*x), censored(*y))
    return float(res.statistic), float(res.pvalue)


def run_times(g: pd.DataFrame, horizon: float) -> tuple[np.ndarray, np.ndarray]:
    """(times, events) of a table's runs: t_fail for a run that diverged or was lost, the horizon
    else; a run whose time is unknown (no t_fail, no horizon recorded) is left out."""
    g = g[g["status"] != "failed"]
    ev = g["status"].isin(FAILED).to_numpy()
    t = pd.to_numeric(g["t_fail"], errors="coerce").to_numpy(dtype=float) if "t_fail" in g else np.full(len(g), np.nan)
    t = np.where(ev & np.isfinite(t), t, horizon)
    known = np.isfinite(t)
    return t[known], ev[known]


@dataclass
class Survival:
    curves: dict[tuple[str, str], Curve]      # (scenario, controller) -> curve
    tests: list[LogRank]
    reference: str
    pooled_curves: dict[str, Curve] = field(default_factory=dict)   # controller -> every scenario's runs together

    @property
    def family(self) -> int:
        return sum(1 for t in self.tests if math.isfinite(t.p))

    def pooled(self, controller: str) -> tuple[int, int]:
        """(events, runs) of a controller over every scenario."""
        cs = [c for (s, k), c in self.curves.items() if k == controller]
        return sum(c.events for c in cs), sum(c.n for c in cs)


def survival(df: pd.DataFrame, scenarios: list[str], controllers: list[str], reference: str,
             horizon: dict[str, float]) -> Survival:
    """KM curves per scenario × controller and the log-rank tests of the reference against the others."""
    curves, tests, data, pooled = {}, [], {}, {}
    by = {k: g for k, g in df.groupby(["scenario", "controller_label"], sort=False)}
    for s in scenarios:
        h = horizon.get(s, math.nan)
        for c in controllers:
            g = by.get((s, c))
            if g is None:
                continue
            t, ev = run_times(g, h)
            data[(s, c)] = (t, ev)
            curves[(s, c)] = kaplan_meier(t, ev, c, s, h)
        if (s, reference) not in data:
            continue
        for c in controllers:
            if c == reference or (s, c) not in data:
                continue
            lr = LogRank(s, c, reference)
            lr.z, lr.p = logrank(data[(s, c)], data[(s, reference)])
            if not math.isfinite(lr.p):
                lr.note = "no run of either failed"
            tests.append(lr)
    for lr, a in zip(tests, holm([t.p for t in tests])):
        lr.p_holm = float(a)
    for c in controllers:
        parts = [data[(s, c)] for s in scenarios if (s, c) in data]
        if parts:
            h = max((horizon.get(s, math.nan) for s in scenarios), default=math.nan)
            pooled[c] = kaplan_meier(np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]),
                                     c, "all scenarios", h)
    return Survival(curves, tests, reference, pooled)
