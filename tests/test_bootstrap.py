"""The exact (ideal) bootstrap of the median and its BCa interval (wmr_exp.report.bootstrap)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats as sps

from wmr_exp.report import bootstrap as B


@pytest.mark.parametrize("n", [4, 5, 6, 7])
def test_median_distribution_is_the_enumeration_of_every_resample(n):
    # all n^n ordered resamples are equally likely: their medians are the bootstrap distribution
    x = np.array([0.3, -1.2, 0.3, 2.5, 0.9, -0.4, 1.7])[:n]   # with a tie
    vals, prob = B.median_distribution(x)
    idx = np.array(list(itertools.product(range(n), repeat=n)))
    want, count = np.unique(np.round(np.median(x[idx], axis=1), 12), return_counts=True)
    assert vals == pytest.approx(want, abs=1e-12)
    assert prob == pytest.approx(count / n ** n, abs=1e-14)


@pytest.mark.parametrize("n, seed", [(8, 1), (13, 2), (14, 3), (14, 4)])
def test_median_bca_is_scipys_bca_in_the_limit_of_many_resamples(n, seed):
    x = np.random.default_rng(seed).lognormal(0.0, 1.0, n)
    lo, hi = B.median_ci(x)
    ref = sps.bootstrap((x,), np.median, n_resamples=100_000, method="BCa", vectorized=True,
                        rng=np.random.default_rng(0)).confidence_interval
    vals, _ = B.median_distribution(x)

    def neighbours(v):   # the bound may sit one atom of the discrete distribution away from scipy's
        i = int(np.argmin(np.abs(vals - v)))
        return vals[max(i - 1, 0)], vals[min(i + 1, vals.size - 1)]

    for mine, theirs in ((lo, ref.low), (hi, ref.high)):
        a, b = neighbours(theirs)
        assert a - 1e-12 <= mine <= b + 1e-12
    assert lo <= np.median(x) <= hi


def test_median_ci_has_no_seed_while_a_resampled_one_moves():
    x = np.array([-1557.0, -1500, -1450, -1371, -1300, -1200, -900, -850, -820, -700, -650, -600, -200, 40])
    lo, hi = B.median_ci(x)
    assert (lo, hi) == B.median_ci(x[::-1].copy())   # a function of the sample only
    lows = {float(sps.bootstrap((x,), np.median, n_resamples=9999, method="BCa", vectorized=True,
                                rng=np.random.default_rng(s)).confidence_interval.low) for s in range(6)}
    assert len(lows) > 1 and min(lows) <= lo <= max(lows)   # the finite-resample bound moves around it


def test_median_ci_of_a_degenerate_sample_is_undefined():
    assert all(math.isnan(v) for v in B.median_ci([2.0, 2.0, 2.0]))
    assert all(math.isnan(v) for v in B.median_ci([1.0, 2.0]))
    assert all(math.isnan(v) for v in B.median_ci([1.0, 2.0, np.inf]))


def test_batched_mean_cis_are_scipys_bca_on_the_same_bootstrap_distribution():
    from types import SimpleNamespace

    rng = np.random.default_rng(7)
    cells = [rng.lognormal(0, 1, 14), rng.normal(3, 1, 14), rng.normal(0, 2, 9), np.array([1.0, 2.0]),
             np.array([2.0, 2.0, 2.0]), np.array([1.0, np.inf, 2.0])]
    got = B.mean_cis(cells)
    for x, (lo, hi) in zip(cells, got):
        if x.size < 3 or not np.all(np.isfinite(x)) or np.all(x == x[0]):
            assert math.isnan(lo) and math.isnan(hi)
            continue
        dist = B.mean_distribution(x[:, None])[:, 0]
        ref = sps.bootstrap((x,), np.mean, n_resamples=0, method="BCa", vectorized=True,
                            bootstrap_result=SimpleNamespace(bootstrap_distribution=dist)).confidence_interval
        assert (lo, hi) == pytest.approx((ref.low, ref.high), rel=1e-10)
    # and close to scipy's own resampling (another seed) for a smooth statistic
    ref = sps.bootstrap((cells[1],), np.mean, method="BCa", rng=np.random.default_rng(0)).confidence_interval
    assert got[1] == pytest.approx((ref.low, ref.high), rel=0.02)


def test_seed_stability_measures_how_far_the_bounds_move():
    rng = np.random.default_rng(3)
    cells = [rng.normal(0, 1, 14) for _ in range(20)] + [np.array([1.0, 1.0, 1.0])]
    worst, median, n = B.seed_stability(cells)
    assert n == 20 and 0 < median <= worst < 0.2   # 9,999 resamples: a few % of the width
    a, b = B.mean_cis(cells[:1]), B.mean_cis(cells[:1], seed=B.BOOT_SEED + 1)
    assert a != b and worst >= max(abs(a[0][0] - b[0][0]), abs(a[0][1] - b[0][1])) / (a[0][1] - a[0][0]) - 1e-12
