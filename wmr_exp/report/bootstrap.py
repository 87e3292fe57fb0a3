"""Bootstrap confidence intervals (SPEC §6.2): BCa, 95 %.

* Means: ``scipy.stats.bootstrap`` (BCa, N_RESAMPLES resamples, seeded with BOOT_SEED).
* Medians (the paired median differences): the *ideal* bootstrap, i.e. the limit of
  infinitely many resamples, computed exactly. The bootstrap distribution of a sample median
  is discrete (its values are the data's order statistics, or means of two of them), so with
  a finite number of resamples a BCa bound jumps between neighbouring values from one seed to
  the next; with the exact distribution there is no seed and no Monte Carlo error. The BCa
  formulas are scipy's (Efron & Tibshirani 1993, 14.3 and (15.36)): ``z0`` from the share of
  resampled medians below the estimate, counting ties as half (scipy's "mean" percentile of
  score), the acceleration ``a`` from the jackknife, and the bounds the quantiles of the
  exact distribution at ``Phi(z0 + (z0 + z)/(1 - a (z0 + z)))``.

The distribution: with the data sorted, ``x_(1) <= ... <= x_(n)``, and ``C_j`` the number of
draws among the ``n`` with index ``<= j`` (``Binomial(n, j/n)``), the ``k``-th order statistic of
a resample is ``<= x_(j)`` exactly when ``C_j >= k``. For odd ``n = 2m + 1`` the median is the
``(m+1)``-th; for even ``n = 2m`` it is the mean of the ``m``-th and the ``(m+1)``-th, whose joint
law follows from the multinomial counts of the index blocks ``[1, a)``, ``{a}``, ``(a, b)``,
``[b, n]`` (:func:`median_distribution`).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy import special, stats

CONFIDENCE = 0.95
N_RESAMPLES = 9999
BOOT_SEED = 20200     # every bootstrap starts from this seed: the report is the same on every render


def bootstrap_ci(x, statistic=np.mean, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """BCa bootstrap CI of ``statistic`` of the sample ``x`` (``scipy.stats.bootstrap``, seeded).

    Returns (nan, nan) for fewer than 3 values, non-finite values, or a degenerate sample
    (all values equal: there is no spread to resample).
    """
    x = np.asarray(x, dtype=float)
    if x.size < 3 or not np.all(np.isfinite(x)) or np.all(x == x[0]):
        return math.nan, math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = stats.bootstrap((x,), statistic, n_resamples=N_RESAMPLES, confidence_level=confidence,
                              method="BCa", vectorized=True, rng=np.random.default_rng(BOOT_SEED))
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    return (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else (math.nan, math.nan)


def _usable(x: np.ndarray) -> bool:
    return x.size >= 3 and bool(np.all(np.isfinite(x))) and not bool(np.all(x == x[0]))


def _bca_levels(theta_b: np.ndarray, theta: np.ndarray, a_hat: np.ndarray, confidence: float):
    """BCa's adjusted levels (columns of ``theta_b`` are the cells), scipy's formulas."""
    below = (theta_b < theta).mean(axis=0)
    at = (theta_b == theta).mean(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        z0 = special.ndtri(below + 0.5 * at)
        alpha = (1.0 - confidence) / 2.0
        out = []
        for z in (special.ndtri(alpha), special.ndtri(1.0 - alpha)):
            num = z0 + z
            out.append(special.ndtr(z0 + num / (1.0 - a_hat * num)))
    return out


def _linear_quantile(sorted_b: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Column j's quantile at q[j] with linear interpolation (numpy's default, as scipy's)."""
    b = sorted_b.shape[0]
    h = np.clip(q, 0.0, 1.0) * (b - 1)
    lo = np.floor(h).astype(int)
    hi = np.minimum(lo + 1, b - 1)
    cols = np.arange(sorted_b.shape[1])
    return sorted_b[lo, cols] + (h - lo) * (sorted_b[hi, cols] - sorted_b[lo, cols])


def mean_distribution(x: np.ndarray, n_resamples: int = N_RESAMPLES, seed: int = BOOT_SEED) -> np.ndarray:
    """The bootstrap distribution of the means of the columns of ``x`` (n × cells), from resampling
    counts drawn once per sample size n (seeded by ``seed`` and n): the same for every cell of size n."""
    n = x.shape[0]
    w = np.random.default_rng((seed, n)).multinomial(n, np.full(n, 1.0 / n), size=n_resamples)
    return (w @ x) / n


def seed_stability(samples, other_seed: int = BOOT_SEED + 1) -> tuple[float, float, int]:
    """How far the BCa bounds of the means move when the resamples are drawn from another seed: (the
    largest and the median shift of a bound, as a share of its interval's width; the cells compared)."""
    a = mean_cis(samples)
    b = mean_cis(samples, seed=other_seed)
    shifts = []
    for (l1, h1), (l2, h2) in zip(a, b):
        w = h1 - l1
        if math.isfinite(w) and w > 0 and math.isfinite(l2):
            shifts.append(max(abs(l2 - l1), abs(h2 - h1)) / w)
    if not shifts:
        return math.nan, math.nan, 0
    return float(np.max(shifts)), float(np.median(shifts)), len(shifts)


def mean_cis(samples, confidence: float = CONFIDENCE, seed: int = BOOT_SEED) -> list[tuple[float, float]]:
    """BCa CIs of the means of many samples at once (the cells of the report's tables).

    The same rules as :func:`bootstrap_ci` (no CI below 3 values, with a non-finite value or without
    spread); N_RESAMPLES resamples, the BCa interval computed as ``scipy.stats.bootstrap`` computes it
    from a bootstrap distribution (tested by handing it this one)."""
    samples = [np.asarray(x, dtype=float) for x in samples]
    out = [(math.nan, math.nan)] * len(samples)
    by_n: dict[int, list[int]] = {}
    for i, x in enumerate(samples):
        if _usable(x):
            by_n.setdefault(x.size, []).append(i)
    for n, idx in by_n.items():
        x = np.column_stack([samples[i] for i in idx])
        theta = x.mean(axis=0)
        theta_b = mean_distribution(x, seed=seed)
        jack = (x.sum(axis=0) - x) / (n - 1)
        u = (n - 1) * (jack.mean(axis=0) - jack)
        den = np.sum(u ** 2, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            a_hat = np.where(den > 0, np.sum(u ** 3, axis=0) / (6.0 * den ** 1.5), 0.0)
        lv1, lv2 = _bca_levels(theta_b, theta, a_hat, confidence)
        srt = np.sort(theta_b, axis=0)
        lo = _linear_quantile(srt, np.nan_to_num(lv1, nan=0.0))
        hi = _linear_quantile(srt, np.nan_to_num(lv2, nan=1.0))
        for k, i in enumerate(idx):
            good = math.isfinite(lv1[k]) and math.isfinite(lv2[k])
            out[i] = (float(lo[k]), float(hi[k])) if good else (math.nan, math.nan)
    return out


def _log_binom_pmf(k, n, p):
    """log P(Binomial(n, p) = k), elementwise, with 0 log 0 = 0 (p may be 0 or 1)."""
    k, n, p = np.broadcast_arrays(np.asarray(k, float), np.asarray(n, float), np.asarray(p, float))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = (special.gammaln(n + 1) - special.gammaln(k + 1) - special.gammaln(n - k + 1)
               + special.xlogy(k, p) + special.xlog1py(n - k, -p))
    return np.where((k < 0) | (k > n), -np.inf, out)


def median_distribution(x) -> tuple[np.ndarray, np.ndarray]:
    """The exact bootstrap distribution of the median of ``x``: (values ascending, probabilities)."""
    xs = np.sort(np.asarray(x, dtype=float))
    n = xs.size
    if n == 0:
        return np.array([]), np.array([])
    j = np.arange(1, n + 1)
    if n % 2:  # odd: the (m+1)-th order statistic; P(X*(m+1) <= x_(j)) = P(C_j >= m + 1)
        m = n // 2
        cdf = stats.binom.sf(m, n, j / n)
        prob = np.diff(np.concatenate([[0.0], cdf]))
        vals = xs
    else:
        m = n // 2
        a, b = np.meshgrid(j, j, indexing="ij")   # X*(m) = x_(a), X*(m+1) = x_(b), a <= b
        c1 = np.arange(m)[:, None, None]          # draws in [1, a): at most m - 1
        # a < b: C_(a-1) = c1, c_a = m - c1, none in (a, b), m draws in [b, n] with at least one at b
        log_head = (special.gammaln(n + 1) - special.gammaln(c1 + 1) - special.gammaln(m - c1 + 1)
                    - special.gammaln(m + 1) + special.xlogy(c1, (a - 1) / n) + (m - c1) * math.log(1.0 / n))
        tail = ((n - b + 1) / n) ** m - ((n - b) / n) ** m
        off = np.exp(special.logsumexp(log_head, axis=0)) * tail
        # a = b: C_(a-1) = c1 <= m - 1 and at least m + 1 - c1 of the other n - c1 draws at a
        head = np.exp(_log_binom_pmf(c1[:, 0, 0], n, (j[:, None] - 1) / n).T)      # (m, n)
        stay = stats.binom.sf((m - c1[:, 0, 0])[:, None], n - c1[:, 0, 0][:, None], 1.0 / (n - j[None, :] + 1))
        diag = np.sum(head * stay, axis=0)
        p = np.where(a < b, off, 0.0)
        p[np.diag_indices(n)] = diag
        keep = p > 0
        vals = 0.5 * (xs[a[keep] - 1] + xs[b[keep] - 1])
        prob = p[keep]
    order = np.argsort(vals, kind="stable")
    vals, prob = vals[order], prob[order]
    uniq, inv = np.unique(vals, return_inverse=True)
    tot = np.zeros(uniq.size)
    np.add.at(tot, inv, prob)
    return uniq, tot / tot.sum()


def _quantile(vals: np.ndarray, cdf: np.ndarray, q: float) -> float:
    """inf{v : F(v) >= q} of a discrete distribution (the limit of scipy's interpolated quantiles)."""
    i = int(np.searchsorted(cdf, q - 1e-12, side="left"))
    return float(vals[min(i, vals.size - 1)])


def median_ci(x, confidence: float = CONFIDENCE) -> tuple[float, float]:
    """BCa CI of the median of ``x`` from its exact bootstrap distribution (no resampling, no seed).

    (nan, nan) for fewer than 3 values, non-finite values or no spread, as :func:`bootstrap_ci`.
    """
    x = np.asarray(x, dtype=float)
    if x.size < 3 or not np.all(np.isfinite(x)) or np.all(x == x[0]):
        return math.nan, math.nan
    theta = float(np.median(x))
    vals, prob = median_distribution(x)
    below = float(prob[vals < theta].sum())
    at = float(prob[vals == theta].sum())
    z0 = special.ndtri(below + 0.5 * at)
    jack = np.array([np.median(np.delete(x, i)) for i in range(x.size)])
    u = (x.size - 1) * (jack.mean() - jack)
    den = float(np.sum(u ** 2))
    a_hat = float(np.sum(u ** 3)) / (6.0 * den ** 1.5) if den > 0 else 0.0
    alpha = (1.0 - confidence) / 2.0
    bounds = []
    for z in (special.ndtri(alpha), special.ndtri(1.0 - alpha)):
        num = z0 + z
        level = special.ndtr(z0 + num / (1.0 - a_hat * num))
        if not math.isfinite(level):
            return math.nan, math.nan
        bounds.append(_quantile(vals, np.cumsum(prob), float(level)))
    return bounds[0], bounds[1]
