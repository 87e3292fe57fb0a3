"""Ranking controllers across scenarios (SPEC §6.3): Friedman's test, average ranks and the
Nemenyi critical difference (Demšar 2006, JMLR 7, sections 3.2.2 and 3.2.3).

The blocks are scenario × seed (a scenario whose every controller gives the same run on every
seed is one block, not many copies). In each block the controllers are ranked on one metric,
lower is better, rank 1 the best; a run that diverged is the worst value (``+inf``), tied with
any other that diverged; ties get their average rank. A block where a controller has no value
(the metric does not apply, or the run failed with an error) is left out for that metric.

* Friedman's test: ``scipy.stats.friedmanchisquare`` over the blocks (its chi-square has the
  tie correction); without ties it equals Demšar's (3),
  ``chi2_F = 12 N / (k (k+1)) [sum_j R_j^2 - k (k+1)^2 / 4]`` on the average ranks ``R_j``.
* Nemenyi's post hoc test: two controllers differ when their average ranks differ by at least
  ``CD = q_alpha sqrt(k (k+1) / (6 N))`` with ``q_alpha`` the studentized range quantile over
  ``sqrt 2`` (``scipy.stats.studentized_range``, infinite degrees of freedom): Demšar's Table 5.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import stats

ALPHA = 0.05


@functools.lru_cache(maxsize=64)
def q_alpha(k: int, alpha: float = ALPHA) -> float:
    """Nemenyi's critical value for k treatments (Demšar 2006, Table 5a: 2.569 for k = 4 at 0.05)."""
    return float(stats.studentized_range.ppf(1.0 - alpha, k, np.inf) / math.sqrt(2.0))


def critical_difference(k: int, n_blocks: int, alpha: float = ALPHA) -> float:
    return q_alpha(k, alpha) * math.sqrt(k * (k + 1) / (6.0 * n_blocks))


def friedman_chi2_from_ranks(avg_ranks, n_blocks: int) -> float:
    """Demšar's (3): Friedman's statistic from the average ranks (no tie correction)."""
    r = np.asarray(avg_ranks, dtype=float)
    k = r.size
    return 12.0 * n_blocks / (k * (k + 1)) * (float(np.sum(r ** 2)) - k * (k + 1) ** 2 / 4.0)


def iman_davenport(chi2: float, k: int, n_blocks: int) -> float:
    """Iman and Davenport's F_F = (N - 1) chi2_F / (N (k - 1) - chi2_F) (Demšar's (4))."""
    den = n_blocks * (k - 1) - chi2
    return (n_blocks - 1) * chi2 / den if den > 0 else math.inf


def block_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks within each row of ``values`` (blocks × controllers), lower value = rank 1, ties averaged,
    ``+inf`` the worst (tied among themselves)."""
    return stats.rankdata(np.asarray(values, dtype=float), axis=1)


@dataclass
class Ranking:
    """One metric's ranking of k controllers over N blocks."""

    metric: str
    controllers: list[str]
    n_blocks: int = 0
    avg_ranks: dict[str, float] = field(default_factory=dict)
    chi2: float = math.nan
    p: float = math.nan
    cd: float = math.nan                 # Nemenyi's critical difference at ALPHA
    groups: list[list[str]] = field(default_factory=list)   # cliques: no two members differ by >= cd
    note: str = ""

    def order(self) -> list[str]:
        return sorted(self.avg_ranks, key=lambda c: (self.avg_ranks[c], self.controllers.index(c)))

    def differ(self, a: str, b: str) -> bool:
        return math.isfinite(self.cd) and abs(self.avg_ranks[a] - self.avg_ranks[b]) >= self.cd


def cliques(avg_ranks: dict[str, float], cd: float) -> list[list[str]]:
    """The maximal runs of controllers (in rank order) whose ranks span less than ``cd``: the bars of a
    critical-difference diagram. Runs of one are left out."""
    order = sorted(avg_ranks, key=avg_ranks.get)
    r = [avg_ranks[c] for c in order]
    spans = []
    for i in range(len(order)):
        j = i
        while j + 1 < len(order) and r[j + 1] - r[i] < cd:
            j += 1
        if j > i and not any(a <= i and j <= b for a, b in spans):
            spans.append((i, j))
    return [order[a:b + 1] for a, b in spans]


def rank(values: np.ndarray, controllers: list[str], metric: str, alpha: float = ALPHA) -> Ranking:
    """Friedman's test and the Nemenyi CD of ``values`` (blocks × controllers; NaN rows dropped)."""
    v = np.asarray(values, dtype=float)
    out = Ranking(metric, list(controllers))
    k = len(controllers)
    if v.ndim != 2 or v.shape[1] != k:
        raise ValueError("values must be blocks x controllers")
    v = v[~np.isnan(v).any(axis=1)]
    out.n_blocks = n = v.shape[0]
    if k < 2 or n < 2:
        out.note = f"too few {'controllers' if k < 2 else 'blocks'} to rank (k = {k}, N = {n})"
        return out
    ranks = block_ranks(v)
    out.avg_ranks = {c: float(x) for c, x in zip(controllers, ranks.mean(axis=0))}
    if k >= 3:
        if np.all(ranks == ranks[:, :1]):   # every block tied throughout: nothing to test
            out.chi2, out.p = 0.0, 1.0
        else:
            res = stats.friedmanchisquare(*(v[:, j] for j in range(k)))
            out.chi2, out.p = float(res.statistic), float(res.pvalue)
    else:
        out.note = "two controllers: see the paired tests"
    out.cd = critical_difference(k, n, alpha)
    out.groups = cliques(out.avg_ranks, out.cd)
    return out


def blocks(df, metric: str, controllers: list[str], deterministic: set[str]) -> np.ndarray:
    """The blocks × controllers matrix of ``metric`` from a sweep's table (one row a run, with
    controller_label, scenario, seed, status): diverged = +inf, failed or missing = NaN; the
    scenarios in ``deterministic`` give one block (their lowest seed)."""
    import pandas as pd

    d = df[["scenario", "seed", "controller_label", "status", metric]].copy()
    v = pd.to_numeric(d[metric], errors="coerce").astype(float)
    v = v.where(d["status"] != "diverged", np.inf).where(d["status"] != "failed", np.nan)
    d["v"] = v
    d = d[d["controller_label"].isin(controllers)]
    if deterministic:
        first = d.groupby("scenario")["seed"].transform("min")
        d = d[~d["scenario"].isin(deterministic) | (d["seed"] == first)]
    table = d.groupby(["scenario", "seed", "controller_label"], sort=True)["v"].first().unstack("controller_label")
    table = table.reindex(columns=controllers)
    return table.to_numpy(dtype=float)
