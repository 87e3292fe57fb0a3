"""Kaplan–Meier curves, median time to failure and log-rank tests on the textbook example
(Freireich et al. 1963, the 6-MP leukaemia remission data; Kleinbaum & Klein, Survival Analysis, ch. 2)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from wmr_exp.report import survival as V

# weeks in remission; 6-MP: 9 relapses, 12 censored; placebo: 21 relapses
MP_EVENTS = [6, 6, 6, 7, 10, 13, 16, 22, 23]
MP_CENSORED = [6, 9, 10, 11, 17, 19, 20, 25, 32, 32, 34, 35]
PLACEBO = [1, 1, 2, 2, 3, 4, 4, 5, 5, 8, 8, 8, 8, 11, 11, 12, 12, 15, 17, 22, 23]


def _mp():
    t = np.array(MP_EVENTS + MP_CENSORED, dtype=float)
    return t, np.array([True] * len(MP_EVENTS) + [False] * len(MP_CENSORED))


def test_kaplan_meier_of_the_6mp_group_is_the_textbooks():
    c = V.kaplan_meier(*_mp(), horizon=35.0)
    steps = {6: 0.857, 7: 0.807, 10: 0.753, 13: 0.690, 16: 0.627, 22: 0.538, 23: 0.448}
    for t, s in steps.items():
        assert c.s[np.flatnonzero(c.t == t)[0]] == pytest.approx(s, abs=5e-4)
    assert c.median == 23.0 and c.events == 9 and c.n == 21
    # the median's CI from the pointwise log-log band: its lower limit first <= 1/2 at 13 weeks, the upper never
    assert c.lo[np.flatnonzero(c.t == 10)[0]] > 0.5 >= c.lo[np.flatnonzero(c.t == 13)[0]]
    assert c.median_lo == 13.0 and math.isinf(c.median_hi)
    assert "9 of 21 fail, median 23 s [13, ∞]" == c.text()


def test_log_rank_of_6mp_against_placebo_is_the_textbooks():
    z, p = V.logrank(_mp(), (np.array(PLACEBO, float), np.ones(len(PLACEBO), bool)))
    assert z ** 2 == pytest.approx(16.79, abs=0.01)   # chi-square on 1 df
    assert z < 0 and p == pytest.approx(4.17e-5, rel=0.01)
    placebo = V.kaplan_meier(np.array(PLACEBO, float), np.ones(len(PLACEBO), bool))
    assert placebo.median == 8.0


def test_survival_from_a_sweep_table():
    rows = []
    for seed in range(6):
        rows.append({"scenario": "s", "controller_label": "ref", "seed": seed,
                     "status": "diverged" if seed < 5 else "ok", "t_fail": 10.0 + seed if seed < 5 else math.inf})
        rows.append({"scenario": "s", "controller_label": "b", "seed": seed, "status": "ok", "t_fail": math.inf})
        rows.append({"scenario": "s", "controller_label": "c", "seed": seed,
                     "status": "lost" if seed == 0 else "failed" if seed == 1 else "ok",
                     "t_fail": 30.0 if seed == 0 else math.inf})
    sv = V.survival(pd.DataFrame(rows), ["s"], ["ref", "b", "c"], "ref", {"s": 60.0})
    ref, b, c = (sv.curves[("s", k)] for k in ("ref", "b", "c"))
    assert (ref.events, ref.n, ref.median) == (5, 6, 12.0)
    assert (b.events, b.median) == (0, math.inf) and b.text() == "none of 6 fails"
    assert (c.events, c.n) == (1, 5)   # the failed run (an error) is left out
    assert [t.controller for t in sv.tests] == ["b", "c"] and sv.family == 2
    want = V.logrank((np.full(6, 60.0), np.zeros(6, bool)),
                     (np.array([10, 11, 12, 13, 14, 60.0]), np.array([1, 1, 1, 1, 1, 0], bool)))
    assert sv.tests[0].p == pytest.approx(want[1]) and sv.tests[0].z < 0   # b fails less than ref
    assert sv.tests[0].p_holm == pytest.approx(min(1, 2 * min(t.p for t in sv.tests)))
