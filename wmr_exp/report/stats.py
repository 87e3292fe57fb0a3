"""Statistics over seeds (SPEC §6.2): bootstrap CIs, CVaR, paired Wilcoxon tests against the
report's reference controller (``report.reference``) with Holm's correction over their family.

Conventions (stated in the report too):

* A scenario is *stochastic* when a seed changes its run. That is decided from what the runs
  wrote: their ``stochastic`` flag (a drawn disturbance, noise, mismatch or initial condition)
  and, in any case, their metrics: a controller whose runs are identical on every seed is one
  run, shown once (n = 1) with no CI and never tested. A scenario where that holds for every
  controller is *deterministic*.
* Means are over the seeds whose run reached the end of its horizon (status ``ok`` or
  ``lost``) and whose metric is not NaN (NaN = not applicable). ``inf`` ("never", e.g. a
  recovery time) makes the mean ``inf`` and the CI undefined; how many seeds were ``inf`` is
  kept. CI of the mean: ``scipy.stats.bootstrap``, BCa, 95 %, 9,999 resamples, seeded.
* Worst case: CVaR at 0.9 of the metric over seeds (every table metric is lower-is-better),
  the Rockafellar–Uryasev estimate on the empirical distribution; a diverged seed is ``+inf``.
* Paired test: two-sided signed-rank test of ``x - x_ref`` over the seeds, paired by seed (its
  exact permutation distribution, ties included: :mod:`.signed_rank`; zero differences dropped). A diverged run counts as
  the worst value (``+inf``) of its seed; a pair where both diverged is a tie and dropped. The
  rank test needs only the order, so ``±inf`` differences enter as the largest ranks. Effect:
  the median paired difference, in the metric's unit, with its BCa CI from the exact bootstrap
  distribution of the median (:func:`.bootstrap.median_ci`: no resampling noise); and the
  matched-pairs rank-biserial correlation ``(W+ - W-) / (W+ + W-)`` (-1: lower than the
  reference on every seed).
* Holm's step-down correction over the family of these tests (every scenario, controller and
  tested metric against the reference); significance is ``p_Holm < 0.05``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ..core.metrics import HEADLINE, METRIC_NAMES
from ..core.status import COMPLETE, DIVERGED, FAILED, LOST, OK
from .bootstrap import BOOT_SEED, CONFIDENCE, N_RESAMPLES, bootstrap_ci, mean_cis, median_ci
from .signed_rank import EXACT_MAX, SIGNIFICANCE, holm, min_p, pairs_needed, rank_signed, signed_rank_p

__all__ = ["BOOT_SEED", "CONFIDENCE", "EXACT_MAX", "N_RESAMPLES", "SIGNIFICANCE", "bootstrap_ci", "holm", "median_ci",
           "min_p", "pairs_needed", "signed_rank_p"]

#: The comparison table's metrics, in column order; every one is lower-is-better.
TABLE_METRICS = (*HEADLINE, "switch_rate", "xi_drift")
#: The metrics tested against the reference: the headline set (SPEC §6.1).
TEST_METRICS = HEADLINE
#: Metrics of the boxplots.
BOX_METRICS = TABLE_METRICS
ALPHA_CVAR = 0.9
MIN_PAIRS = 3          # below this no test is run at all


@dataclass
class Cell:
    """Mean and its CI of one metric over seeds (or the single value of a run shown once)."""

    n: int = 0
    n_inf: int = 0
    mean: float = math.nan
    lo: float = math.nan
    hi: float = math.nan
    single: bool = False     # the same run on every seed: one value, no CI
    best: bool = False
    sample: np.ndarray | None = field(default=None, repr=False)   # values whose CI is still to compute


def mean_ci(values, single: bool = False, ci: bool = True) -> Cell:
    """The mean of the values (NaN dropped) and, with ``ci``, its BCa CI; ``cell.sample`` keeps the
    values a CI is computed from when ``ci`` is False (the tables batch them: :func:`fill_cis`)."""
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if single:
        x = x[:1]
    cell = Cell(n=int(x.size), n_inf=int(np.isinf(x).sum()), single=single)
    if not x.size:
        return cell
    if cell.n_inf:
        cell.mean = float(np.mean(x)) if np.all(np.isposinf(x[np.isinf(x)])) else math.nan
        return cell
    cell.mean = float(np.mean(x))
    if ci:
        cell.lo, cell.hi = mean_cis([x])[0]
    else:
        cell.sample = x
    return cell


def fill_cis(cells: list[Cell], keep: bool = False) -> None:
    """The BCa CIs of many cells' means at once (:func:`.bootstrap.mean_cis`); ``keep`` leaves the
    samples on the cells (for the seed-stability check)."""
    todo = [c for c in cells if getattr(c, "sample", None) is not None]
    for c, (lo, hi) in zip(todo, mean_cis([c.sample for c in todo])):
        c.lo, c.hi = lo, hi
        if not keep:
            c.sample = None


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
    """One controller against the reference on one metric."""

    n: int = 0              # pairs compared (both values known, not both diverged)
    n_nonzero: int = 0
    n_worst: int = 0        # pairs where one side diverged (worst value)
    n_tied: int = 0         # pairs dropped because both are +inf
    p: float = math.nan
    p_holm: float = math.nan
    r: float = math.nan     # rank-biserial correlation of x - x_paper
    median_diff: float = math.nan
    lo: float = math.nan    # BCa CI of the median difference (exact bootstrap)
    hi: float = math.nan
    rel_diff: float = math.nan  # median difference / |median of the reference|
    note: str = ""

    @property
    def significant(self) -> bool:
        return math.isfinite(self.p_holm) and self.p_holm < SIGNIFICANCE


def paired_test(x: pd.Series, ref: pd.Series) -> Paired:
    """Wilcoxon signed-rank of ``x - ref`` over the seeds (index) in both; ``+inf`` = diverged."""
    x, ref = x[~x.index.duplicated()], ref[~ref.index.duplicated()]  # one run per seed (scenarios ensure it)
    both = pd.concat([x.rename("x"), ref.rename("ref")], axis=1, join="inner").astype(float).sort_index()
    return paired_arrays(both["x"].to_numpy(), both["ref"].to_numpy())


def paired_arrays(xv: np.ndarray, rv: np.ndarray) -> Paired:
    """:func:`paired_test` on two arrays already paired element by element (NaN: no value)."""
    keep = ~np.isnan(xv) & ~np.isnan(rv)
    xv, rv = xv[keep], rv[keep]
    tied = np.isposinf(xv) & np.isposinf(rv)  # both diverged / never: a tie
    xv, rv = xv[~tied], rv[~tied]
    out = Paired(n=int(xv.size), n_tied=int(tied.sum()))
    if out.n == 0:
        out.note = ("every pair is a tie at ∞ (both diverged or never)" if out.n_tied
                    else "no seed with a value in both")
        return out
    with np.errstate(invalid="ignore"):
        d = xv - rv
    if np.isnan(d).any():  # -inf vs -inf cannot occur (every metric is >= 0); guard anyway
        d = d[~np.isnan(d)]
        out.n = d.size
    out.n_worst = int(np.isinf(d).sum())
    out.median_diff = float(np.median(d))
    ref_fin = rv[np.isfinite(rv)]
    med_ref = float(np.median(ref_fin)) if len(ref_fin) else math.nan
    out.rel_diff = out.median_diff / abs(med_ref) if med_ref and math.isfinite(med_ref) else math.nan
    if not out.n_worst:
        out.lo, out.hi = median_ci(d)
    nz = d[d != 0]
    out.n_nonzero = int(nz.size)
    if out.n < MIN_PAIRS:
        out.note = f"too few seeds for a test (n = {out.n})"
        return out
    if out.n_nonzero == 0:  # no difference to rank: not a test (and not in the family)
        out.r = 0.0
        out.note = "identical on every seed: not tested"
        return out
    ranked, ranks = rank_signed(nz)
    w_plus, w_minus = float(ranks[ranked > 0].sum()), float(ranks[ranked < 0].sum())
    out.r = (w_plus - w_minus) / (w_plus + w_minus)
    out.p = signed_rank_p(ranked, ranks)
    if min_p(out.n_nonzero) > SIGNIFICANCE:
        out.note = f"too few seeds for p < {SIGNIFICANCE:g} (smallest possible p = {min_p(out.n_nonzero):.3g})"
    return out


@dataclass
class ScenarioStats:
    name: str
    controllers: list[str]
    counts: dict[str, dict[str, int]]                 # controller -> {runs, ok, lost, diverged, failed}
    table: dict[str, dict[str, Cell]]                 # controller -> metric -> Cell
    worst: dict[str, dict[str, float]]                # controller -> metric -> CVaR
    worst_best: dict[str, set[str]] = field(default_factory=dict)  # metric -> controllers with lowest CVaR
    tests: dict[str, dict[str, Paired]] = field(default_factory=dict)  # controller -> metric -> Paired
    max_pairs: int = 0
    stochastic: bool = True
    copies: list[str] = field(default_factory=list)   # controllers whose runs are the same on every seed
    drawn: dict[str, tuple[float, float]] = field(default_factory=dict)  # drawn_* column -> (min, max) over seeds
    reference: str = ""
    n_seeds: int = 0          # distinct seeds of the scenario
    star_min: int = 0         # fewest finished runs a cell needs for ★ (a majority of the seeds)


def majority(n: int) -> int:
    """Fewest of ``n`` that are more than half."""
    return n // 2 + 1


def _mark_best(values: dict[str, float]) -> set[str]:
    finite = {k: v for k, v in values.items() if v is not None and math.isfinite(v)}
    if not finite:
        return set()
    low = min(finite.values())
    tol = 1e-12 * max(1.0, abs(low))
    return {k for k, v in finite.items() if v - low <= tol}


def identical_runs(g: pd.DataFrame) -> bool:
    """True when every run of ``g`` (one controller in one scenario) has the same status and
    metrics: the seed did not change the run."""
    cols = [c for c in METRIC_NAMES if c in g]
    return _identical(g[cols].to_numpy(dtype=float), g["status"].to_numpy())


def _identical(vals: np.ndarray, status: np.ndarray) -> bool:
    if len(vals) < 2:
        return True
    same = np.all((vals == vals[0]) | (np.isnan(vals) & np.isnan(vals[0])))
    return bool(same and len(set(status)) == 1)


def per_seed(g: pd.DataFrame, metrics) -> pd.DataFrame:
    """The metrics of each seed's run for the paired tests (index: seed): +inf for a diverged run,
    none for a failed one."""
    out = _per_seed(g[list(metrics)].to_numpy(dtype=float), g["status"].to_numpy(), g["seed"].to_numpy())
    return pd.DataFrame(out[1], index=out[0], columns=list(metrics))


def _per_seed(vals: np.ndarray, status: np.ndarray, seeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    keep = status != FAILED
    v = vals[keep].copy()
    v[status[keep] == DIVERGED] = np.inf
    sd = seeds[keep]
    _, first = np.unique(sd, return_index=True)   # one run per seed
    first = np.sort(first)
    return sd[first], v[first]


def _paired_by_seed(a: tuple, b: tuple, metrics) -> dict[str, "Paired"]:
    common, ia, ib = np.intersect1d(a[0], b[0], return_indices=True)
    return {m: paired_arrays(a[1][ia, j], b[1][ib, j]) for j, m in enumerate(metrics)}


def scenario_stats(df: pd.DataFrame, name: str, controllers: list[str], reference: str = "paper") -> ScenarioStats:
    """Tables of one scenario (``df`` holds its rows only), and the paired tests against ``reference``.

    A cell is marked best (★) only among the controllers whose mean covers a majority of the
    scenario's seeds (a run shown once because it is the same on every seed covers them all): a
    mean over the few runs of a controller that mostly failed is not a win."""
    df = df.sort_values("seed", kind="stable")
    labels = df["controller_label"].to_numpy()
    present = [c for c in controllers if c in set(labels)]
    cols = list(dict.fromkeys([*TABLE_METRICS, *[c for c in METRIC_NAMES if c in df]]))
    allv = df[cols].to_numpy(dtype=float)
    status = df["status"].to_numpy()
    seeds = df["seed"].to_numpy(dtype=float)
    rows = {c: np.flatnonzero(labels == c) for c in present}
    tcols = [cols.index(m) for m in TABLE_METRICS]
    test_cols = [cols.index(m) for m in TEST_METRICS]
    flagged = ("stochastic" in df and df["stochastic"].notna().any()
               and not bool(df["stochastic"].fillna(False).astype(bool).any()))
    copies = [c for c in present if flagged or _identical(allv[rows[c]], status[rows[c]])]
    counts, table, worst = {}, {}, {}
    for c in present:
        st, vals = status[rows[c]], allv[rows[c]][:, tcols]
        counts[c] = {"runs": len(st), **{s: int((st == s).sum()) for s in (OK, LOST, DIVERGED, FAILED)}}
        done = np.isin(st, COMPLETE)
        single = c in copies
        table[c] = {m: mean_ci(vals[done, j], single, ci=False) for j, m in enumerate(TABLE_METRICS)}
        tail_rows = np.flatnonzero(np.isin(st, [*COMPLETE, DIVERGED]))[:1 if single else None]
        tail = np.where((st[tail_rows] == DIVERGED)[:, None], np.inf, vals[tail_rows])
        worst[c] = {m: cvar(tail[:, j]) for j, m in enumerate(TABLE_METRICS)}
    fill_cis([cell for by in table.values() for cell in by.values()], keep=True)
    n_seeds = int(pd.Series(seeds).nunique())
    star_min = majority(n_seeds)
    for m in TABLE_METRICS:  # a best needs something to beat, and a majority of the seeds behind it
        eligible = {c: table[c][m].mean for c in present
                    if table[c][m].n >= star_min or (table[c][m].single and table[c][m].n
                                                     and counts[c]["ok"] + counts[c]["lost"] == counts[c]["runs"])}
        for c in _mark_best(eligible):
            table[c][m].best = len(present) > 1
    worst_best = {m: _mark_best({c: worst[c][m] for c in present}) if len(present) > 1 else set()
                  for m in TABLE_METRICS}
    stochastic = len(copies) < len(present)
    drawn = {c[len("drawn_"):]: (float(df[c].min()), float(df[c].max())) for c in sorted(df.columns)
             if c.startswith("drawn_") and df[c].notna().any()}
    out = ScenarioStats(name, present, counts, table, worst, worst_best, stochastic=stochastic, copies=copies,
                        drawn=drawn, reference=reference, n_seeds=n_seeds, star_min=star_min)
    if reference in rows and stochastic and reference not in copies:
        r = rows[reference]
        ref = _per_seed(allv[r][:, test_cols], status[r], seeds[r])
        for c in present:
            if c == reference or c in copies:
                continue
            mine = _per_seed(allv[rows[c]][:, test_cols], status[rows[c]], seeds[rows[c]])
            out.tests[c] = _paired_by_seed(mine, ref, TEST_METRICS)
            out.max_pairs = max([out.max_pairs, *(t.n for t in out.tests[c].values())])
    return out


@dataclass
class Family:
    """A family of tests corrected together (Holm)."""

    size: int = 0
    significant: int = 0
    best_p: float = math.nan        # smallest raw p
    best_holm: float = math.nan     # smallest Holm-adjusted p
    needed_pairs: int = 0           # pairs with which the smallest possible p survives the correction


def correct(scenarios: list[ScenarioStats]) -> Family:
    """Holm over every p-value of the report; fills each test's ``p_holm``."""
    tests = [t for st in scenarios for by_metric in st.tests.values() for t in by_metric.values()]
    adj = holm([t.p for t in tests])
    for t, a in zip(tests, adj):
        t.p_holm = float(a)
    size = int(np.sum(~np.isnan(adj)))
    fam = Family(size=size, significant=sum(t.significant for t in tests))
    if size:
        fam.best_p = float(np.nanmin([t.p for t in tests]))
        fam.best_holm = float(np.nanmin(adj))
        fam.needed_pairs = pairs_needed(SIGNIFICANCE, size)
    return fam


def all_scenarios(sweep, reference: str) -> tuple[list[ScenarioStats], Family]:
    groups = {s: g for s, g in sweep.df.groupby("scenario", sort=False)}
    out = [scenario_stats(groups[s], s, sweep.controllers, reference) for s in sweep.scenarios if s in groups]
    return out, correct(out)
