"""Statistics over seeds: mean with a t-based 95 % CI, CVaR, the paired Wilcoxon test vs ``paper``.

Conventions (stated in the report too):

* Means and CIs are over the seeds whose run finished (status ``ok``) and whose metric is
  not NaN (NaN = not applicable). ``inf`` ("never", e.g. a convergence time) makes the
  mean ``inf`` and the CI undefined; how many seeds were ``inf`` is kept.
* CI: ``mean ± t_{0.975, n-1} · s / sqrt(n)`` (``scipy.stats.t``, ``scipy.stats.sem``);
  none for ``n < 2``.
* Worst case: CVaR at 0.9 of the metric over seeds (every metric here is
  lower-is-better), the Rockafellar–Uryasev estimate on the empirical distribution;
  a diverged seed counts as ``+inf``.
* Paired test: two-sided ``scipy.stats.wilcoxon(x, x_paper)`` over the seeds both runs
  finished with finite values, paired by seed (defaults: exact distribution for small n,
  zero differences dropped). Effect size: the matched-pairs rank-biserial correlation
  ``(W+ - W-) / (W+ + W-)`` of ``x - x_paper`` (-1: lower than ``paper`` on every seed).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import stats

from ..core.metrics import HEADLINE

#: The comparison table's metrics, in column order; every one is lower-is-better.
TABLE_METRICS = (*HEADLINE, "switch_rate", "xi_drift")
#: Metrics of the boxplots.
BOX_METRICS = TABLE_METRICS
REFERENCE = "paper"
ALPHA_CVAR = 0.9
MIN_PAIRS = 3          # below this no test is run at all
SIGNIFICANCE = 0.05


def min_p(n: int) -> float:
    """Smallest two-sided p the exact signed-rank test can give with n nonzero pairs."""
    return 2.0 ** (1 - n) if n > 0 else 1.0


def pairs_needed() -> int:
    n = 1
    while min_p(n) > SIGNIFICANCE:
        n += 1
    return n


@dataclass
class Cell:
    """Mean ± CI of one metric over seeds."""

    n: int = 0
    n_inf: int = 0
    mean: float = math.nan
    half: float = math.nan   # CI half-width
    lo: float = math.nan
    hi: float = math.nan
    best: bool = False


def mean_ci(values) -> Cell:
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    n = int(x.size)
    cell = Cell(n=n, n_inf=int(np.isinf(x).sum()))
    if n == 0:
        return cell
    if cell.n_inf:
        cell.mean = float(np.mean(x)) if np.all(np.isposinf(x[np.isinf(x)])) else math.nan
        return cell
    cell.mean = float(np.mean(x))
    if n >= 2:
        sem = float(stats.sem(x))
        cell.half = float(stats.t.ppf(0.975, n - 1) * sem) if sem > 0 else 0.0
        cell.lo, cell.hi = cell.mean - cell.half, cell.mean + cell.half
    return cell


def cvar(values, alpha: float = ALPHA_CVAR) -> float:
    """Conditional value at risk (upper tail) of the empirical distribution of ``values``.

    ``VaR + E[(X - VaR)+] / (1 - alpha)`` with ``VaR`` the alpha-quantile (inverted CDF);
    NaNs are dropped, ``+inf`` propagates.
    """
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if not x.size:
        return math.nan
    var = float(np.quantile(x, alpha, method="inverted_cdf"))
    if math.isinf(var):
        return var
    with np.errstate(invalid="ignore"):
        return float(var + np.mean(np.maximum(x - var, 0.0)) / (1.0 - alpha))


@dataclass
class Paired:
    """One controller against ``paper`` on one metric."""

    n: int = 0              # pairs with finite values in both
    n_nonzero: int = 0
    p: float = math.nan
    r: float = math.nan     # rank-biserial correlation of x - x_paper
    median_diff: float = math.nan
    rel_diff: float = math.nan  # median difference / |median of paper|
    note: str = ""


def paired_test(x: pd.Series, ref: pd.Series) -> Paired:
    """Wilcoxon signed-rank over the seeds (index) present and finite in both series."""
    x, ref = x[~x.index.duplicated()], ref[~ref.index.duplicated()]  # one run per seed (scenarios ensure it)
    both = pd.concat([x.rename("x"), ref.rename("ref")], axis=1, join="inner").astype(float)
    both = both[np.isfinite(both["x"]) & np.isfinite(both["ref"])].sort_index()
    out = Paired(n=len(both))
    if out.n == 0:
        out.note = "no seed with a finite value in both"
        return out
    d = (both["x"] - both["ref"]).to_numpy()
    out.median_diff = float(np.median(d))
    med_ref = float(np.median(both["ref"]))
    out.rel_diff = out.median_diff / abs(med_ref) if med_ref != 0 else math.nan
    nz = d[d != 0]
    out.n_nonzero = int(nz.size)
    if out.n < MIN_PAIRS:
        out.note = f"too few seeds for a test (n = {out.n})"
        return out
    if out.n_nonzero == 0:
        out.p, out.r = 1.0, 0.0
        out.note = "identical on every seed"
        return out
    ranks = stats.rankdata(np.abs(nz))
    w_plus, w_minus = float(ranks[nz > 0].sum()), float(ranks[nz < 0].sum())
    out.r = (w_plus - w_minus) / (w_plus + w_minus)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        out.p = float(stats.wilcoxon(both["x"].to_numpy(), both["ref"].to_numpy()).pvalue)
    if min_p(out.n_nonzero) > SIGNIFICANCE:
        out.note = f"too few seeds for p < {SIGNIFICANCE:g} (smallest possible p = {min_p(out.n_nonzero):.3g})"
    return out


@dataclass
class ScenarioStats:
    name: str
    controllers: list[str]
    counts: dict[str, dict[str, int]]                 # controller -> {runs, ok, diverged, failed}
    table: dict[str, dict[str, Cell]]                 # controller -> metric -> Cell
    worst: dict[str, dict[str, float]]                # controller -> metric -> CVaR
    worst_best: dict[str, set[str]] = field(default_factory=dict)  # metric -> controllers with lowest CVaR
    tests: dict[str, dict[str, Paired]] = field(default_factory=dict)  # controller -> metric -> Paired
    max_pairs: int = 0


def _mark_best(values: dict[str, float]) -> set[str]:
    finite = {k: v for k, v in values.items() if v is not None and math.isfinite(v)}
    if not finite:
        return set()
    low = min(finite.values())
    tol = 1e-12 * max(1.0, abs(low))
    return {k for k, v in finite.items() if v - low <= tol}


def scenario_stats(df: pd.DataFrame, name: str, controllers: list[str]) -> ScenarioStats:
    """Tables of one scenario (``df`` holds its rows only)."""
    present = [c for c in controllers if c in set(df["controller_label"])]
    counts, table, worst = {}, {}, {}
    by_ctrl = {c: g for c, g in df.groupby("controller_label", sort=False)}
    for c in present:
        g = by_ctrl[c]
        st = g["status"]
        counts[c] = {"runs": len(g), "ok": int((st == "ok").sum()), "diverged": int((st == "diverged").sum()),
                     "failed": int((st == "failed").sum())}
        ok = g[st == "ok"]
        table[c] = {m: mean_ci(ok[m]) for m in TABLE_METRICS}
        tail = g[st.isin(["ok", "diverged"])]
        worst[c] = {m: cvar(np.where(tail["status"] == "diverged", np.inf, tail[m])) for m in TABLE_METRICS}
    for m in TABLE_METRICS:  # a best needs something to beat
        for c in _mark_best({c: table[c][m].mean for c in present}):
            table[c][m].best = len(present) > 1
    worst_best = {m: _mark_best({c: worst[c][m] for c in present}) if len(present) > 1 else set()
                  for m in TABLE_METRICS}
    out = ScenarioStats(name, present, counts, table, worst, worst_best)
    if REFERENCE in by_ctrl:
        ref = by_ctrl[REFERENCE]
        ref = ref[ref["status"] == "ok"].set_index("seed")
        for c in present:
            if c == REFERENCE:
                continue
            g = by_ctrl[c]
            g = g[g["status"] == "ok"].set_index("seed")
            out.tests[c] = {m: paired_test(g[m], ref[m]) for m in TABLE_METRICS}
            out.max_pairs = max([out.max_pairs, *(t.n for t in out.tests[c].values())])
    return out


def all_scenarios(sweep) -> list[ScenarioStats]:
    groups = {s: g for s, g in sweep.df.groupby("scenario", sort=False)}
    return [scenario_stats(groups[s], s, sweep.controllers) for s in sweep.scenarios if s in groups]
