"""Friedman's test, average ranks and Nemenyi's critical difference against Demšar (2006)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from wmr_exp.report import ranking as K

# Demšar 2006, Table 5(a): Nemenyi's q_alpha for k = 2 .. 10
Q05 = [1.960, 2.343, 2.569, 2.728, 2.850, 2.949, 3.031, 3.102, 3.164]
Q10 = [1.645, 2.052, 2.291, 2.459, 2.589, 2.693, 2.780, 2.855, 2.920]


def test_nemenyi_critical_values_are_demsars_table_5():
    # the table's third decimal is rounded from older quantile tables: within 1.5e-3
    assert [K.q_alpha(k, 0.05) for k in range(2, 11)] == pytest.approx(Q05, abs=1.5e-3)
    assert [K.q_alpha(k, 0.10) for k in range(2, 11)] == pytest.approx(Q10, abs=1.5e-3)


def test_demsars_worked_example():
    # section 3.2.4: C4.5, C4.5+m, C4.5+cf, C4.5+m+cf on 14 data sets
    avg = {"C4.5": 3.143, "C4.5+m": 2.000, "C4.5+cf": 2.893, "C4.5+m+cf": 1.964}
    chi2 = K.friedman_chi2_from_ranks(list(avg.values()), 14)
    assert chi2 == pytest.approx(9.28, abs=0.01)
    assert K.iman_davenport(chi2, 4, 14) == pytest.approx(3.69, abs=0.01)
    assert K.critical_difference(4, 14, 0.05) == pytest.approx(1.25, abs=0.005)
    assert K.critical_difference(4, 14, 0.10) == pytest.approx(1.12, abs=0.005)
    # at 0.05 no pair differs (the largest gap, 3.143 - 1.964 = 1.179, is below 1.25): one group;
    # at 0.10 C4.5 differs from C4.5+m+cf (1.179) and C4.5+m (1.143), not from C4.5+cf (0.250)
    assert K.cliques(avg, K.critical_difference(4, 14, 0.05)) == [["C4.5+m+cf", "C4.5+m", "C4.5+cf", "C4.5"]]
    assert K.cliques(avg, K.critical_difference(4, 14, 0.10)) == [["C4.5+m+cf", "C4.5+m", "C4.5+cf"],
                                                                   ["C4.5+cf", "C4.5"]]


def test_rank_is_scipys_friedman_over_the_blocks():
    rng = np.random.default_rng(0)
    base = rng.normal(0, 1, (30, 1))
    v = base + np.array([0.0, 0.3, 0.6, 0.05]) + rng.normal(0, 0.5, (30, 4))
    v[3, 2] = np.inf            # a divergence: the worst of its block
    v[4, :2] = np.inf           # two: tied as the worst
    v[5, 1] = np.nan            # not applicable: the block is left out
    r = K.rank(v, list("abcd"), "m")
    keep = ~np.isnan(v).any(axis=1)
    assert r.n_blocks == 29
    res = sps.friedmanchisquare(*v[keep].T)
    assert r.chi2 == pytest.approx(res.statistic) and r.p == pytest.approx(res.pvalue)
    want = sps.rankdata(v[keep], axis=1).mean(axis=0)
    assert [r.avg_ranks[c] for c in "abcd"] == pytest.approx(want)
    assert sps.rankdata(v[4])[:2].tolist() == [3.5, 3.5]
    assert r.order()[0] == "a" and r.cd == pytest.approx(K.critical_difference(4, 29))
    # without ties the statistic is Demšar's formula on the average ranks
    w = v[keep & np.isfinite(v).all(axis=1)]
    assert K.rank(w, list("abcd"), "m").chi2 == pytest.approx(
        K.friedman_chi2_from_ranks(sps.rankdata(w, axis=1).mean(axis=0), w.shape[0]))


def test_blocks_from_a_sweep_table():
    rows = []
    for scen, stochastic in (("s", True), ("d", False)):
        for seed in range(3):
            for c, val in (("a", 1.0), ("b", 2.0), ("c", 3.0)):
                v = val + (seed if stochastic else 0)
                st = "diverged" if (scen, seed, c) == ("s", 1, "a") else "failed" if (scen, seed, c) == ("s", 2, "c") else "ok"
                rows.append({"scenario": scen, "seed": seed, "controller_label": c, "status": st, "m": v})
    b = K.blocks(pd.DataFrame(rows), "m", ["a", "b", "c"], {"d"})
    assert b.shape == (4, 3)   # 3 seeds of s, 1 of the deterministic d
    s1 = [row for row in b if math.isinf(row[0])]
    assert len(s1) == 1 and s1[0][1] == 3.0
    assert np.isnan(b).any(axis=1).sum() == 1   # the failed run's block: dropped by rank()
