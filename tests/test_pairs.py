"""All-pairs tests pooled over scenario × seed blocks, and the reference's both-running tests."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from wmr_exp.report import pairs as P
from wmr_exp.report import stats as S


def test_pooled_test_is_the_signed_rank_test_of_the_log_ratios():
    rng = np.random.default_rng(0)
    scale = np.repeat([0.01, 1.0, 100.0], 10)        # three scenarios of very different sizes
    b = scale * rng.uniform(1, 2, 30)
    a = b * np.exp(rng.normal(-0.2, 0.3, 30))
    t = P.pooled_test(a, b, "m", "a", "b", "full")
    d = np.log(a / b)
    assert t.n == 30 and t.p == pytest.approx(sps.wilcoxon(d).pvalue, rel=1e-10)
    assert t.ratio == pytest.approx(np.exp(np.median(d)))
    # a raw difference would let the largest scenario decide: not what is tested
    assert t.p != pytest.approx(sps.wilcoxon(a - b).pvalue)


def test_diverged_runs_and_zeros_in_the_pooled_test():
    a = np.array([1.0, np.inf, np.inf, 0.0, 2.0, 3.0, np.nan])
    b = np.array([2.0, 1.0, np.inf, 0.0, 0.0, 4.0, 1.0])
    d = P.log_ratio(a, b)
    assert d[0] == pytest.approx(math.log(0.5)) and np.isposinf(d[1]) and d[2] == 0 and d[3] == 0
    assert np.isposinf(d[4]) and np.isnan(d[6])
    t = P.pooled_test(a, b, "m", "a", "b", "full")
    assert t.n == 6 and t.n_a_worse == 2 and t.n_b_worse == 0


def test_all_pairs_and_holm_over_the_family():
    rng = np.random.default_rng(1)
    v = rng.uniform(1, 2, (40, 3)) * np.array([1.0, 1.5, 1.02])
    tests = P.all_pairs({"m": v, "k": v[:, ::-1].copy()}, ["x", "y", "z"])
    assert [(t.metric, t.a, t.b) for t in tests][:3] == [("m", "x", "y"), ("m", "x", "z"), ("m", "y", "z")]
    size = P.correct(tests)
    assert size == 6
    assert [t.p_holm for t in tests] == pytest.approx(list(S.holm([t.p for t in tests])))
    xy = tests[0]
    assert xy.significant and xy.ratio < 1 and xy.r < 0


def _look():
    rows = []
    for seed in range(8):
        for a, b in (("q", "p"), ("p", "q")):
            xa, xb = (1.0 + seed, 2.0 + 2 * seed) if a == "q" else (2.0 + 2 * seed, 1.0 + seed)
            rows.append({"scenario": "s", "seed": seed, "a": a, "b": b, "end": 10.0 + seed, "x_a": xa, "x_b": xb})
    return pd.DataFrame(rows)


def test_reference_window_tests_are_paired_tests_over_the_seeds():
    got = P.reference_window_tests(_look(), "e_mean", "p", ["p", "q"])
    t = got[("s", "q")]
    want = S.paired_test(pd.Series(1.0 + np.arange(8)), pd.Series(2.0 + 2 * np.arange(8)))
    assert (t.n, t.p, t.median_diff) == (want.n, want.p, want.median_diff) and t.r == -1.0
    pooled = P.window_pair_tests(_look(), "e_mean", ["p", "q"], set())
    assert len(pooled) == 1 and pooled[0].a == "p" and pooled[0].ratio == pytest.approx(2.0 * 1.0)
