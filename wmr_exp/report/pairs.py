"""Every pair of controllers, and the reference's comparisons while both run (SPEC §6.3).

* All pairs, per metric, pooled over the scenario × seed blocks (a deterministic scenario is one
  block): the paired signed-rank test of ``log(x_X / x_Y)`` over the blocks in which both have a
  value. The log ratio makes scenarios of different scales comparable (a difference in m·s would
  let the scenario with the largest errors decide); its median, ``exp``, is the effect: "X's
  metric is 0.62 times Y's in the median block". A diverged run is ``+inf`` (ratio ``inf`` or 0
  against a finite one; two are a tie and dropped), as a 0 against a positive value.
* The same on the both-running window metrics (:mod:`.both_running`), every pair of runs
  compared on their common window.
* The reference against each other controller, per scenario, on the both-running window metrics:
  :func:`.stats.paired_test` over the seeds, beside the full-horizon test.

Each is one family for Holm's correction; its size is stated in the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .signed_rank import SIGNIFICANCE, holm, wilcoxon
from .stats import Paired, paired_test


@dataclass
class PairTest:
    metric: str
    a: str
    b: str
    form: str                # "full" | "both"
    n: int = 0               # blocks compared (not both diverged)
    n_a_worse: int = 0       # blocks where only a diverged / had the worst value inf
    n_b_worse: int = 0
    p: float = math.nan
    p_holm: float = math.nan
    r: float = math.nan      # rank-biserial of log(a / b): -1 = a lower in every block
    ratio: float = math.nan  # exp(median log(a / b))

    @property
    def significant(self) -> bool:
        return math.isfinite(self.p_holm) and self.p_holm < SIGNIFICANCE


def log_ratio(a, b) -> np.ndarray:
    """log(a / b) elementwise for non-negative metrics: inf/inf and 0/0 are ties (0), NaN stays NaN."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log(a) - np.log(b)
    tie = ((a == b) & (np.isinf(a) | (a == 0)))
    return np.where(tie, 0.0, out)


def pooled_test(a_vals, b_vals, metric: str, a: str, b: str, form: str) -> PairTest:
    d = log_ratio(a_vals, b_vals)
    d = d[~np.isnan(d)]
    t = PairTest(metric, a, b, form, n=int(d.size), n_a_worse=int(np.isposinf(d).sum()),
                 n_b_worse=int(np.isneginf(d).sum()))
    if not d.size:
        return t
    t.ratio = float(np.exp(np.median(d)))
    if d.size >= 3:
        t.p, t.r, _ = wilcoxon(d)
    return t


def all_pairs(blocks: dict[str, np.ndarray], controllers: list[str], form: str = "full") -> list[PairTest]:
    """``blocks[metric]``: blocks × controllers (NaN: no value). Every unordered pair, every metric."""
    out = []
    for m, v in blocks.items():
        for i, a in enumerate(controllers):
            for j in range(i + 1, len(controllers)):
                out.append(pooled_test(v[:, i], v[:, j], m, a, controllers[j], form))
    return out


def correct(tests: list) -> int:
    """Holm over ``tests`` (fills p_holm); the family's size."""
    adj = holm([t.p for t in tests])
    for t, q in zip(tests, adj):
        t.p_holm = float(q)
    return int(np.sum(~np.isnan(adj)))


def window_pair_tests(look: pd.DataFrame, metric: str, controllers: list[str],
                      deterministic: set[str]) -> list[PairTest]:
    """All pairs on the both-running windows: ``look`` from :func:`.both_running.lookup` (one row an
    ordered pair of runs with x_a, x_b on their common window)."""
    look = look[look["a"].isin(controllers) & look["b"].isin(controllers)]
    if deterministic:
        first = look.groupby("scenario")["seed"].transform("min")
        look = look[~look["scenario"].isin(deterministic) | (look["seed"] == first)]
    by = {k: g for k, g in look.groupby(["a", "b"], sort=False)}
    out = []
    for i, a in enumerate(controllers):
        for b in controllers[i + 1:]:
            g = by.get((a, b))
            if g is None:
                out.append(PairTest(metric, a, b, "both"))
                continue
            out.append(pooled_test(g["x_a"].to_numpy(float), g["x_b"].to_numpy(float), metric, a, b, "both"))
    return out


def reference_window_tests(look: pd.DataFrame, metric: str, reference: str,
                           controllers: list[str]) -> dict[tuple[str, str], Paired]:
    """(scenario, controller) -> the paired test of controller − reference over the seeds, each pair of
    runs on its common window."""
    sel = look[(look["b"] == reference) & (look["a"] != reference) & look["a"].isin(controllers)]
    out = {}
    for (scen, c), g in sel.groupby(["scenario", "a"], sort=False):
        g = g[g["end"].notna()]
        x = pd.Series(g["x_a"].to_numpy(float), index=g["seed"].to_numpy())
        ref = pd.Series(g["x_b"].to_numpy(float), index=g["seed"].to_numpy())
        out[(scen, c)] = paired_test(x, ref)
    return out
