"""Window metrics while both runs still run, and the robust ξ̂ rates (issue 21, points 4 and 6)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from wmr_exp.core.metrics import chatter_rms, control_effort, iae_post, peak_post
from wmr_exp.report import both_running as W
from wmr_exp.report import robust_rates as X

DT = 1e-3


def _run(T=20.0, seed=0):
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, T, DT)
    e = 0.1 * np.exp(-t) + 0.01 * (1 + np.sin(0.7 * t)) + 0.002 * rng.standard_normal(t.size) ** 2
    tau = np.column_stack([np.sin(2 * t) + 0.2 * np.sign(np.sin(2 * np.pi * 180 * t)), np.cos(3 * t)])
    return t, e, tau


def test_window_metrics_equal_the_core_metrics_on_the_same_window():
    t, e, tau = _run()
    ends = [9.0, 14.5, 20.0]
    v = W.window_values(t, e, tau, 5.0, ends, 20.0, DT, 50.0)
    for row, end in zip(v, ends):
        k = t < end - 1e-12
        n_w = int(((t >= 5.0) & k).sum())
        assert row[0] == pytest.approx(iae_post(t[k], e[k], DT, 5.0) / (n_w * DT), rel=1e-9)
        assert row[1] == pytest.approx(peak_post(t[k], e[k], 5.0), rel=1e-12)
        w = (t >= 5.0) & k
        assert row[3] == pytest.approx(control_effort(tau[w], DT) / (n_w * DT), rel=1e-9)
    # on the full window the high-pass is the core's chatter_rms exactly
    assert v[2, 2] == pytest.approx(chatter_rms(t, tau, DT, 5.0, 50.0), rel=1e-9)
    # a shorter window uses the same filtered signal (filtered once on the run's usable part)
    assert v[0, 2] == pytest.approx(chatter_rms(t[t < 9.0], tau[t < 9.0], DT, 5.0, 50.0), rel=0.05)


def test_a_blow_up_after_the_window_changes_nothing():
    t, e, tau = _run()
    e2, tau2 = e.copy(), tau.copy()
    e2[t > 15.8] = 1e6
    tau2[t > 15.8] = 1e8
    a = W.window_values(t, e, tau, 5.0, [15.5], 20.0, DT, 50.0)
    b = W.window_values(t, e2, tau2, 5.0, [15.5], W.own_end("diverged", 16.0, 20.0), DT, 50.0)
    assert b[0] == pytest.approx(a[0], rel=1e-3)
    assert W.own_end("diverged", 16.0, 20.0) == 15.5 and W.own_end("ok", math.inf, 20.0) == 20.0


def test_pairs_end_before_the_earlier_failure():
    rows = [{"run_dir": f"{c}{s}", "scenario": "x", "seed": s, "controller_label": c, "status": st, "t_fail": tf}
            for c, s, st, tf in (("p", 0, "diverged", 12.0), ("q", 0, "ok", math.inf), ("p", 1, "lost", 5.8),
                                 ("q", 1, "ok", math.inf), ("r", 0, "failed", math.inf))]
    pairs = W.pair_ends(pd.DataFrame(rows), {"x": 60.0}, 5.0)
    got = {(a, b, s): e for a, b, s, e in zip(pairs["a"], pairs["b"], pairs["seed"], pairs["end"])}
    assert got[("p", "q", 0)] == got[("q", "p", 0)] == 11.5
    assert math.isnan(got[("p", "q", 1)])      # 5.8 - 0.5 leaves less than MIN_WINDOW after T_tr
    assert not any("r" in k for k in got)      # an error: no comparison
    req = W.requests(pairs)
    assert req["q0"] == (60.0, [11.5]) and "p1" not in req


# --------------------------------------------------------------------------- robust rates (point 6)
def test_a_rate_stops_before_the_divergence():
    # xi_2 climbs at 1.88 per s, then blows up from 12.6 to 1.8e7 in the last 0.1 s before the divergence at 30 s
    t = np.arange(0.0, 30.0, DT)
    xi = np.zeros((t.size, 3))
    xi[:, 2] = 1.88 * t
    xi[t >= 29.9, 2] = np.geomspace(12.6, 1.8e7, int((t >= 29.9).sum()))
    naive = np.polyfit(t[t >= 15.0], xi[t >= 15.0, 2], 1)[0]
    assert naive > 50   # the blow-up decides a slope that takes in the last samples
    m = X.xi_motion(t, xi, X.measured_end("diverged", 30.0, 60.0))
    assert m["rate"][2] == pytest.approx(1.88, rel=1e-6) and m["window"] == pytest.approx((14.75, 29.5))


def test_a_rise_right_after_an_onset_is_not_a_drift():
    # the dead zone: xi constant, then a rise in the 72 ms after the step at 35.57 s, then constant again
    t = np.arange(0.0, 60.0, DT)
    xi = np.ones((t.size, 3))
    rise = (t >= 35.57) & (t < 35.642)
    xi[:, 0] += np.cumsum(rise) * 0.01
    with_onset = X.xi_motion(t, xi, 60.0, [35.57], 5.0)
    assert with_onset["rise"][0] == 0.0 and with_onset["rel"][0] == 0.0 and math.isnan(with_onset["last_move"])
    without = X.xi_motion(t, xi, 60.0)
    assert without["rel"][0] > 0.1 and without["last_move"] == pytest.approx(35.642, abs=2 * DT)
    # a rise outside the onset window still counts
    xi[t >= 50.0, 1] += 0.5
    assert X.xi_motion(t, xi, 60.0, [35.57], 5.0)["rel"][1] == pytest.approx(0.5 / 1.5)
