"""Probability of improvement and performance profiles (Agarwal et al. 2021, "Deep RL at the edge
of the statistical precipice", NeurIPS; SPEC §6.3).

* ``P(X better than Y) = (1/M) sum_m P(X_m < Y_m)`` over the M scenarios, where ``P(X_m < Y_m)``
  is the share of the pairs (run of X, run of Y) in scenario m in which X's metric is lower,
  ties counting half: the Mann–Whitney U of Y against X over ``N_X N_Y`` (runs are independent
  draws, so every pair is compared, not only the same seed). A diverged run is ``+inf``.
  0.5: no tendency; 1: X lower in every comparison.
* Its CI: the stratified bootstrap (runs resampled with replacement within each scenario and
  controller, independently; N_BOOT replicates, seeded; percentile interval), as in the paper.
* Performance profiles (Dolan & Moré 2002, which Agarwal et al. recommend as score
  distributions): per block (scenario × seed) the ratio of each controller's metric to the best
  in the block; ``rho_X(tau)`` is the share of blocks where X is within ``tau`` times the best
  (a diverged run never is; a best of 0 is matched only by 0).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from .bootstrap import BOOT_SEED, CONFIDENCE

N_BOOT = 2000


def pair_matrix(x, y) -> np.ndarray:
    """S[i, j] = 1 if x_i < y_j, 1/2 if equal, 0 otherwise (lower is better; inf = inf is a tie)."""
    x = np.asarray(x, dtype=float)[:, None]
    y = np.asarray(y, dtype=float)[None, :]
    return (x < y).astype(float) + 0.5 * (x == y)


def prob_better(tasks_x: list, tasks_y: list) -> float:
    """P(X better than Y): the mean over the tasks (scenarios) of the pairwise win share."""
    vals = [pair_matrix(x, y).mean() for x, y in zip(tasks_x, tasks_y) if len(x) and len(y)]
    return float(np.mean(vals)) if vals else math.nan


@dataclass
class Improvement:
    x: str
    y: str
    p: float          # P(x better than y)
    lo: float
    hi: float
    tasks: int


class StratifiedBootstrap:
    """Resampling counts per (task, controller, number of runs), drawn when first needed from a
    generator seeded by the key (so a cell's resamples do not depend on which others exist) and
    shared by every pair and metric."""

    def __init__(self, n_boot: int = N_BOOT, seed: int = BOOT_SEED):
        self.n_boot, self.seed = n_boot, seed
        self._counts: dict[tuple[str, str, int], np.ndarray] = {}

    def counts(self, task: str, controller: str, n: int) -> np.ndarray:
        key = (task, controller, n)
        if key not in self._counts:
            rng = np.random.default_rng([self.seed, zlib.crc32(task.encode()), zlib.crc32(controller.encode()), n])
            idx = rng.integers(0, n, size=(self.n_boot, n))
            flat = (idx + n * np.arange(self.n_boot)[:, None]).ravel()   # replicate b's draws in [b n, (b + 1) n)
            self._counts[key] = np.bincount(flat, minlength=self.n_boot * n).reshape(self.n_boot, n).astype(float)
        return self._counts[key]

    def replicates(self, task: str, cx: str, cy: str, x, y) -> np.ndarray:
        """P*(X_m < Y_m) for each bootstrap replicate."""
        wx, wy = self.counts(task, cx, len(x)), self.counts(task, cy, len(y))
        s = pair_matrix(x, y)
        return np.sum((wx @ s) * wy, axis=1) / (len(x) * len(y))


def improvement(values: dict[tuple[str, str], np.ndarray], tasks: list[str], cx: str, cy: str,
                boot: StratifiedBootstrap, confidence: float = CONFIDENCE) -> Improvement:
    """``values[(task, controller)]``: the metric of each run (the order of the runs is the order the
    bootstrap's counts refer to)."""
    used = [t for t in tasks if len(values.get((t, cx), ())) and len(values.get((t, cy), ()))]
    if not used:
        return Improvement(cx, cy, math.nan, math.nan, math.nan, 0)
    p = prob_better([values[(t, cx)] for t in used], [values[(t, cy)] for t in used])
    reps = np.mean([boot.replicates(t, cx, cy, values[(t, cx)], values[(t, cy)]) for t in used], axis=0)
    a = (1.0 - confidence) / 2.0
    lo, hi = np.quantile(reps, [a, 1.0 - a])
    return Improvement(cx, cy, p, float(lo), float(hi), len(used))


def mirrored(imp: Improvement) -> Improvement:
    """P(Y better than X) from P(X better than Y): 1 - p on every replicate (the pair matrix of (Y, X) is
    1 minus the transpose of (X, Y)'s), so the interval mirrors too."""
    return Improvement(imp.y, imp.x, 1.0 - imp.p, 1.0 - imp.hi, 1.0 - imp.lo, imp.tasks)


def block_ratios(blocks: np.ndarray) -> np.ndarray:
    """blocks × controllers -> each value over its block's best (rows with a NaN left out)."""
    v = np.asarray(blocks, dtype=float)
    v = v[~np.isnan(v).any(axis=1)]
    best = v.min(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(v == best, 1.0, np.where(best > 0, v / best, np.inf))
    return np.where(np.isfinite(best), r, np.where(np.isinf(v), np.inf, 1.0))


def profile(ratios: np.ndarray, taus: np.ndarray) -> np.ndarray:
    """rho[c, i]: the share of blocks where controller c is within taus[i] times the best."""
    r = np.asarray(ratios, dtype=float)
    if not r.size:
        return np.full((r.shape[1] if r.ndim == 2 else 0, len(taus)), np.nan)
    return (r.T[:, :, None] <= np.asarray(taus)[None, None, :]).mean(axis=1)
