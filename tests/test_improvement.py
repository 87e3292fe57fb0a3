"""Probability of improvement with stratified-bootstrap CIs, and performance profiles."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats as sps

from wmr_exp.report import improvement as I


def _values(rng):
    vals = {}
    for t, shift in (("a", 0.3), ("b", -0.1), ("c", 0.0)):
        vals[(t, "x")] = rng.normal(0.0, 1.0, 10)
        vals[(t, "y")] = rng.normal(shift, 1.0, 12)
    vals[("c", "x")][:2] = np.inf   # diverged runs: the worst, tied with each other
    vals[("c", "y")][:1] = np.inf
    return vals


def test_probability_of_improvement_is_the_mean_mann_whitney_share():
    vals = _values(np.random.default_rng(0))
    want = np.mean([sps.mannwhitneyu(vals[(t, "y")], vals[(t, "x")]).statistic / (10 * 12) for t in "abc"])
    boot = I.StratifiedBootstrap(n_boot=500)
    imp = I.improvement(vals, ["a", "b", "c"], "x", "y", boot)
    assert imp.p == pytest.approx(want, rel=1e-12) and imp.tasks == 3
    assert imp.lo < imp.p < imp.hi
    back = I.improvement(vals, ["a", "b", "c"], "y", "x", boot)
    assert back.p == pytest.approx(1 - imp.p)
    assert (back.lo, back.hi) == pytest.approx((1 - imp.hi, 1 - imp.lo))   # the same replicates, mirrored


def test_the_bootstrap_is_stratified_by_scenario():
    # x wins every comparison in task a and loses every one in task b: each task's share is 1 and 0
    # whatever is resampled, so the CI collapses to 0.5; pooling runs across tasks would not
    vals = {("a", "x"): np.arange(5.0), ("a", "y"): 10 + np.arange(5.0),
            ("b", "x"): 30 + np.arange(5.0), ("b", "y"): 20 + np.arange(5.0)}
    boot = I.StratifiedBootstrap(n_boot=300)
    imp = I.improvement(vals, ["a", "b"], "x", "y", boot)
    assert imp.p == 0.5 and imp.lo == imp.hi == 0.5
    # resampling the pooled runs instead moves the share between replicates
    rng = np.random.default_rng(0)
    px, py = np.concatenate([vals[("a", "x")], vals[("b", "x")]]), np.concatenate([vals[("a", "y")], vals[("b", "y")]])
    pooled = [I.pair_matrix(rng.choice(px, 10), rng.choice(py, 10)).mean() for _ in range(50)]
    assert np.ptp(pooled) > 0.2


def test_bootstrap_replicates_match_an_explicit_resampling():
    rng = np.random.default_rng(1)
    x, y = rng.normal(0, 1, 6), rng.normal(0.5, 1, 7)
    boot = I.StratifiedBootstrap(n_boot=50)
    reps = boot.replicates("t", "x", "y", x, y)
    assert boot.counts("t", "x", 6).sum(axis=1).tolist() == [6.0] * 50   # n draws a replicate
    for b in range(5):   # the counts are a resample: repeat each run as often as drawn
        xs = np.repeat(x, boot.counts("t", "x", 6)[b].astype(int))
        ys = np.repeat(y, boot.counts("t", "y", 7)[b].astype(int))
        assert reps[b] == pytest.approx(sps.mannwhitneyu(ys, xs).statistic / (6 * 7))


def test_performance_profile_of_a_small_table():
    blocks = np.array([[1.0, 2.0, 4.0],
                       [3.0, 3.0, np.inf],
                       [2.0, 1.0, 1.5],
                       [0.0, 0.0, 1.0],
                       [np.inf, np.inf, np.inf],
                       [1.0, np.nan, 1.0]])   # a block with a missing value: left out
    r = I.block_ratios(blocks)
    assert r.shape == (5, 3)
    assert r[0].tolist() == [1.0, 2.0, 4.0] and r[1].tolist() == [1.0, 1.0, np.inf]
    assert r[2].tolist() == [2.0, 1.0, 1.5] and r[3].tolist() == [1.0, 1.0, np.inf] and np.isinf(r[4]).all()
    rho = I.profile(r, np.array([1.0, 1.5, 2.0, 4.0]))
    assert rho[0].tolist() == [0.6, 0.6, 0.8, 0.8]
    assert rho[2].tolist() == [0.0, 0.2, 0.2, 0.4]
