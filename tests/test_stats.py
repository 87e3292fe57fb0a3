"""The report's statistics (SPEC §6.2) on inputs whose answers are known."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from wmr_exp.core.metrics import METRIC_NAMES
from wmr_exp.report import stats as S


# --------------------------------------------------------------------------- Holm
def test_holm_on_a_known_vector():
    # sorted: 0.005 * 4 = 0.02, 0.01 * 3 = 0.03, 0.03 * 2 = 0.06, 0.04 * 1 = 0.04 -> cummax 0.06
    p = [0.01, 0.04, 0.03, 0.005]
    assert S.holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    # capped at 1, NaN is not a test (not counted in m)
    assert S.holm([0.5, np.nan, 0.2]) == pytest.approx([0.5, np.nan, 0.4], nan_ok=True)
    assert S.holm([0.9, 0.8]) == pytest.approx([1.0, 1.0])
    assert S.holm([]).size == 0
    # Holm rejects at least what Bonferroni does and is never below the raw p
    rng = np.random.default_rng(0)
    q = rng.uniform(0, 0.1, 50)
    adj = S.holm(q)
    assert np.all(adj >= q) and np.all(adj <= np.minimum(1, 50 * q) + 1e-15)


def test_smallest_exact_signed_rank_p():
    for n in (3, 6, 10, 13):
        d = np.arange(1.0, n + 1)
        assert sps.wilcoxon(d).pvalue == pytest.approx(S.min_p(n), rel=1e-12)  # all of one sign: 2 / 2^n
    assert S.pairs_needed() == 6           # 2^-5 = 0.031 < 0.05
    assert S.pairs_needed(0.05, 160) == 13  # 2^-12 * 160 = 0.039 < 0.05, 2^-11 * 160 = 0.078


# --------------------------------------------------------------------------- bootstrap
def test_bca_ci_of_the_mean_approaches_the_normal_interval():
    x = np.random.default_rng(1).normal(3.0, 2.0, 400)
    lo, hi = S.bootstrap_ci(x)
    half = 1.96 * x.std(ddof=1) / math.sqrt(x.size)
    assert lo == pytest.approx(x.mean() - half, abs=0.05 * half)
    assert hi == pytest.approx(x.mean() + half, abs=0.05 * half)
    assert S.bootstrap_ci(x) == (lo, hi)  # seeded: the same on every call


def test_no_ci_without_spread_or_samples():
    assert all(math.isnan(v) for v in S.bootstrap_ci([2.0, 2.0, 2.0, 2.0]))
    assert all(math.isnan(v) for v in S.bootstrap_ci([1.0, 2.0]))
    cell = S.mean_ci([5.0, 5.0, 5.0], single=True)
    assert cell.n == 1 and cell.mean == 5.0 and math.isnan(cell.lo)
    cell = S.mean_ci([1.0, np.inf, 2.0])
    assert cell.n_inf == 1 and cell.mean == math.inf


# --------------------------------------------------------------------------- paired test
def seeds(values):
    return pd.Series(values, index=range(len(values)), dtype=float)


def test_paired_test_matches_scipy_and_gives_the_effect_in_units():
    rng = np.random.default_rng(2)
    ref = rng.uniform(1, 2, 12)
    x = ref - 0.3 + rng.normal(0, 0.05, 12)
    t = S.paired_test(seeds(x), seeds(ref))
    assert t.n == 12 and t.n_worst == 0
    assert t.p == pytest.approx(sps.wilcoxon(x - ref).pvalue, rel=1e-12)
    assert t.p == pytest.approx(S.min_p(12))  # lower on every seed
    assert t.r == -1.0
    assert t.median_diff == pytest.approx(np.median(x - ref))
    assert t.lo < t.median_diff < t.hi and t.hi < 0


def test_a_diverged_seed_is_the_worst_value():
    ref = seeds([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    x = seeds([0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5])
    ref_div = ref.copy()
    ref_div[[0, 3]] = np.inf  # paper diverged on two seeds: the other is better there
    t = S.paired_test(x, ref_div)
    assert t.n == 7 and t.n_worst == 2 and t.r == -1.0
    assert t.p == pytest.approx(S.min_p(7))
    both = x.copy()
    both[[0]] = np.inf  # both diverged on seed 0: a tie, dropped
    t2 = S.paired_test(both, ref_div)
    assert t2.n == 6 and t2.n_worst == 1
    # the ranks see inf as the largest |difference|: one inf against six small ones
    x3 = seeds([1.1, 2.1, 3.1, 4.1, 5.1, 6.1, np.inf])
    t3 = S.paired_test(x3, ref)
    d = np.array([0.1] * 6 + [100.0])
    assert t3.p == pytest.approx(sps.wilcoxon(d).pvalue)
    assert t3.median_diff == pytest.approx(0.1)


# --------------------------------------------------------------------------- deterministic scenarios
def frame(controller_values: dict, stochastic=None) -> pd.DataFrame:
    rows = []
    for c, vals in controller_values.items():
        for seed, v in enumerate(vals):
            row = {m: 1.0 for m in METRIC_NAMES}
            row.update(iae_pos_post=v, status="ok", seed=seed, controller_label=c, scenario="s")
            if stochastic is not None:
                row["stochastic"] = stochastic
            rows.append(row)
    return pd.DataFrame(rows)


def test_copies_are_one_run_not_a_sample():
    df = frame({"paper": [2.0] * 10, "no_adapt": [1.0] * 10})
    st = S.scenario_stats(df, "s", ["paper", "no_adapt"])
    assert not st.stochastic and set(st.copies) == {"paper", "no_adapt"}
    assert st.table["paper"]["iae_pos_post"].n == 1 and st.table["paper"]["iae_pos_post"].single
    assert st.tests == {}  # never tested
    # the runs' own flag says deterministic even where floating noise would differ
    df2 = frame({"paper": [2.0, 2.0 + 1e-16, 2.0], "no_adapt": [1.0, 1.0, 1.0]}, stochastic=False)
    assert not S.scenario_stats(df2, "s", ["paper", "no_adapt"]).stochastic


def test_a_stochastic_scenario_is_tested_and_corrected_over_the_family():
    rng = np.random.default_rng(3)
    ref = rng.uniform(1, 2, 13)
    df = frame({"paper": ref, "no_adapt": ref - 0.5, "classic_smc": ref + rng.normal(0, 0.1, 13)}, stochastic=True)
    st = S.scenario_stats(df, "s", ["paper", "no_adapt", "classic_smc"])
    assert st.stochastic and not st.copies
    fam = S.correct([st])
    ps = [t.p for by in st.tests.values() for t in by.values()]
    # only iae_pos_post differs between the controllers: the other metrics are equal pairs, not tests
    assert fam.size == sum(np.isfinite(ps)) == 2
    t = st.tests["no_adapt"]["iae_pos_post"]
    assert t.p_holm == pytest.approx(min(1.0, fam.size * S.min_p(13)))  # the smallest p of the family
    assert t.significant == (fam.size * S.min_p(13) < 0.05)
    assert st.table["paper"]["iae_pos_post"].n == 13


def test_one_controller_copies_in_a_stochastic_scenario():
    rng = np.random.default_rng(4)
    df = frame({"paper": rng.uniform(1, 2, 8), "ideal": [0.3] * 8}, stochastic=True)
    st = S.scenario_stats(df, "s", ["paper", "ideal"])
    assert st.stochastic and st.copies == ["ideal"] and "ideal" not in st.tests
    assert st.table["ideal"]["iae_pos_post"].n == 1 and st.table["paper"]["iae_pos_post"].n == 8


def test_tied_ranks_use_the_exact_permutation_distribution():
    # ties: scipy's wilcoxon runs its exact permutation test for n <= 13; ours is the same distribution
    d = np.array([1.0, 1.0, 2.0, -3.0, 4.0, 4.0, 4.0, 5.0, -6.0, 7.0])
    ranks = sps.rankdata(np.abs(d))
    assert S.signed_rank_p(d, ranks) == pytest.approx(sps.wilcoxon(d).pvalue, rel=1e-12)
    d2 = np.array([2.0] * 12 + [-1.0])  # all tied but one
    assert S.signed_rank_p(d2, sps.rankdata(np.abs(d2))) == pytest.approx(sps.wilcoxon(d2).pvalue, rel=1e-12)


def test_tied_ranks_beyond_scipys_exact_range_match_the_full_enumeration():
    # 16 pairs with ties (several diverged seeds tied as the worst): every one of the 2^16 sign patterns
    rng = np.random.default_rng(5)
    d = np.round(rng.normal(0.4, 1.0, 16), 0)
    d[d == 0] = 0.5
    d[:3] = 1e9
    ranks = sps.rankdata(np.abs(d))
    assert np.unique(ranks).size < ranks.size
    perm = sps.permutation_test((np.sign(d),), lambda s, axis: np.sum(ranks * (s > 0), axis=axis),
                                permutation_type="samples", vectorized=True, n_resamples=2 ** 16,
                                alternative="two-sided").pvalue   # n_resamples >= 2^n: exact enumeration
    assert S.signed_rank_p(d, ranks) == pytest.approx(perm, rel=1e-9)


def test_without_ties_the_exact_distribution_is_scipys_for_every_n():
    rng = np.random.default_rng(6)
    for n in (4, 9, 25, 49):
        d = rng.normal(0.2, 1.0, n)
        assert S.signed_rank_p(d, sps.rankdata(np.abs(d))) == pytest.approx(sps.wilcoxon(d).pvalue, rel=1e-10)


def test_very_many_pairs_use_the_tie_corrected_normal_approximation():
    rng = np.random.default_rng(3)
    d = np.round(rng.normal(0.1, 1.0, S.EXACT_MAX + 30), 1)
    d = d[d != 0]
    d[:6] = 1e9
    ranks = sps.rankdata(np.abs(d))
    assert S.signed_rank_p(d, ranks) == pytest.approx(sps.wilcoxon(d, method="approx").pvalue, rel=1e-12)
