"""The paired signed-rank test, its exact null distribution with tied ranks, and Holm's correction.

``signed_rank_p(d, ranks)`` is the two-sided p of Wilcoxon's signed-rank statistic ``W+``
(the sum of the ranks of ``|d|`` whose difference is positive). Under the null hypothesis
each sign is + or - with probability 1/2, independently, so ``W+ = sum_i r_i B_i`` with
``B_i ~ Bernoulli(1/2)``; its distribution is computed exactly by convolution over the
ranks (mid-ranks are multiples of 1/2: the sums are counted on ``2 r_i``), for any ties.
This is the permutation distribution ``scipy.stats.permutation_test`` enumerates over the
``2^n`` sign patterns, and, without ties, ``scipy.stats.wilcoxon``'s exact distribution,
in ``O(n^3)`` instead of ``O(2^n)``.

The p-value is ``min(1, 2 min(P(W+ <= w), P(W+ >= w)))``, as both of those define it.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import stats

SIGNIFICANCE = 0.05
EXACT_MAX = 400   # pairs: beyond, the tie-corrected normal approximation (scipy.stats.wilcoxon, 'approx')


def min_p(n: int) -> float:
    """Smallest two-sided p the exact signed-rank test can give with n nonzero pairs: 2 / 2^n."""
    return 2.0 ** (1 - n) if n > 0 else 1.0


def pairs_needed(alpha: float = SIGNIFICANCE, family: int = 1) -> int:
    """Fewest pairs with which the signed-rank test can reach ``p < alpha / family``."""
    n = 1
    while min_p(n) * family >= alpha:
        n += 1
    return n


def holm(p) -> np.ndarray:
    """Holm's step-down adjusted p-values (NaN entries are not tests: left NaN, not counted).

    With the ``m`` p-values sorted, ``p_(1) <= ... <= p_(m)``, the adjusted value of the
    ``i``-th is ``max_{j <= i} min(1, (m - j + 1) p_(j))``.
    """
    p = np.asarray(p, dtype=float)
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(~np.isnan(p))
    m = idx.size
    if not m:
        return out
    order = idx[np.argsort(p[idx], kind="stable")]
    adj = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(adj)
    return out


def null_distribution(ranks) -> np.ndarray:
    """P(2 W+ = k), k = 0 .. 2 sum(ranks), for the given (mid-)ranks under random signs."""
    twice = np.rint(2.0 * np.asarray(ranks, dtype=float)).astype(np.int64)
    if np.any(np.abs(twice - 2.0 * np.asarray(ranks, dtype=float)) > 1e-9):
        raise ValueError("ranks must be multiples of 1/2 (ranks or mid-ranks)")
    dist = np.zeros(int(twice.sum()) + 1)
    dist[0] = 1.0
    top = 0
    for r in twice:
        new = 0.5 * dist[:top + r + 1].copy()
        new[r:] += 0.5 * dist[:top + 1]
        dist[:top + r + 1] = new
        top += r
    return dist


def signed_rank_p(d: np.ndarray, ranks: np.ndarray) -> float:
    """Two-sided p of the signed-rank test of the nonzero differences ``d`` (their ``ranks``).

    Exact for up to EXACT_MAX pairs, ties included (:func:`null_distribution`); beyond, the
    normal approximation with the tie correction (``scipy.stats.wilcoxon(method='approx')``).
    """
    d = np.asarray(d, dtype=float)
    ranks = np.asarray(ranks, dtype=float)
    if ranks.size > EXACT_MAX:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return float(stats.wilcoxon(d, method="approx").pvalue)
    dist = null_distribution(ranks)
    w = int(round(2.0 * float(ranks[d > 0].sum())))
    cdf = np.cumsum(dist)
    lower = cdf[w]
    upper = 1.0 - (cdf[w - 1] if w > 0 else 0.0)
    return float(min(1.0, 2.0 * min(lower, upper)))


def rank_signed(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Finite stand-ins and ranks of the nonzero differences ``d``: ``±inf`` (one side diverged)
    become ``±(2 max|finite| + 1)``, which the ranks see as the largest, tied among themselves."""
    finite_abs = np.abs(d[np.isfinite(d)])
    big = 2.0 * float(finite_abs.max()) + 1.0 if finite_abs.size else 1.0
    ranked = np.where(np.isinf(d), np.sign(d) * big, d)
    return ranked, stats.rankdata(np.abs(ranked))


def wilcoxon(d) -> tuple[float, float, int]:
    """Two-sided signed-rank test of the paired differences ``d`` (NaN dropped, zeros dropped,
    ``±inf`` the largest ranks). Returns ``(p, r, n_nonzero)`` with ``r`` the matched-pairs
    rank-biserial correlation ``(W+ - W-) / (W+ + W-)``; ``p`` and ``r`` NaN without a nonzero pair."""
    d = np.asarray(d, dtype=float)
    nz = d[~np.isnan(d) & (d != 0)]
    if not nz.size:
        return math.nan, math.nan, 0
    ranked, ranks = rank_signed(nz)
    w_plus, w_minus = float(ranks[ranked > 0].sum()), float(ranks[ranked < 0].sum())
    return signed_rank_p(ranked, ranks), (w_plus - w_minus) / (w_plus + w_minus), int(nz.size)
