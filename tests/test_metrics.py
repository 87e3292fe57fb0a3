"""Tests of wmr_exp.core.metrics on signals whose answers are known in closed form.

Every expected value is worked out by hand here (from the SPEC's rectangle-rule
formulas), never copied from the code's output.
"""

import math

import numpy as np
import pytest

from wmr_exp.core import metrics as m

DT = 1e-3


def grid(n, dt=DT, t0=0.0):
    return t0 + np.arange(n) * dt


# ------------------------------------------------------------------ error integrals
def test_constant_error_integrals():
    n, c = 500, -0.3
    t, e = grid(n), np.full(n, c)
    assert m.iae(e, DT) == pytest.approx(0.3 * n * DT, rel=1e-12)
    assert m.ise(e, DT) == pytest.approx(0.09 * n * DT, rel=1e-12)
    # sum_k k dt * 0.3 * dt = 0.3 dt^2 N(N-1)/2
    assert m.itae(t, e, DT) == pytest.approx(0.3 * DT**2 * n * (n - 1) / 2, rel=1e-12)
    assert m.rmse(e) == pytest.approx(0.3, rel=1e-12)


def test_dt_factor_matters():
    e = np.ones(100)
    assert m.iae(e, 0.01) == pytest.approx(1.0)
    assert m.iae(e, 0.02) == pytest.approx(2.0)
    assert m.ise(e, 0.01) == pytest.approx(1.0)


def test_ramp_error_integrals():
    n = 1000
    t = grid(n)
    e = t.copy()  # e_k = k dt
    assert m.iae(e, DT) == pytest.approx(DT**2 * n * (n - 1) / 2, rel=1e-12)
    # sum (k dt)^2 dt = dt^3 (N-1) N (2N-1) / 6
    assert m.ise(e, DT) == pytest.approx(DT**3 * (n - 1) * n * (2 * n - 1) / 6, rel=1e-12)
    assert m.itae(t, e, DT) == pytest.approx(DT**3 * (n - 1) * n * (2 * n - 1) / 6, rel=1e-12)
    # rectangle rule, not trapezoid: trapezoid would give dt^2 (N-1)^2 / 2
    assert m.iae(e, DT) != pytest.approx(DT**2 * (n - 1) ** 2 / 2, rel=1e-6)


def test_step_error_integrals():
    n, k_s, a = 1000, 300, 2.0
    t = grid(n)
    e = np.where(np.arange(n) >= k_s, a, 0.0)
    assert m.iae(e, DT) == pytest.approx(a * (n - k_s) * DT, rel=1e-12)
    assert m.ise(e, DT) == pytest.approx(a**2 * (n - k_s) * DT, rel=1e-12)
    # sum_{k>=k_s} k dt * a * dt = a dt^2 (sum_{k<N} k - sum_{k<k_s} k)
    expected = a * DT**2 * (n * (n - 1) / 2 - k_s * (k_s - 1) / 2)
    assert m.itae(t, e, DT) == pytest.approx(expected, rel=1e-12)


def test_sine_rms_and_ise():
    amp, f, n = 1.7, 5.0, 2000  # 2 s = 10 whole periods
    t = grid(n)
    e = amp * np.sin(2 * np.pi * f * t)
    assert m.rmse(e) == pytest.approx(amp / math.sqrt(2), rel=1e-12)
    assert m.ise(e, DT) == pytest.approx(amp**2 / 2 * n * DT, rel=1e-12)


# ------------------------------------------------------------------- settling times
def test_settle_time_always_ok():
    t = grid(10, t0=0.5)
    assert m.settle_time(t, np.ones(10, bool)) == t[0] == 0.5


def test_settle_time_never():
    t = grid(10)
    assert m.settle_time(t, np.zeros(10, bool)) == math.inf
    ok = np.ones(10, bool)
    ok[-1] = False  # lost at the very end: not settled
    assert m.settle_time(t, ok) == math.inf


def test_settle_time_only_last_sample():
    t = grid(10)
    ok = np.zeros(10, bool)
    ok[-1] = True
    assert m.settle_time(t, ok) == pytest.approx(9 * DT)


def test_settle_time_oscillating_then_settled():
    t = grid(20)
    ok = np.array([True, False] * 5 + [True] * 10)  # last False at k = 9
    assert m.settle_time(t, ok) == pytest.approx(10 * DT)


def test_conv_time_needs_both_tolerances():
    n = 1000
    t = grid(n)
    e_pos = np.where(t < 0.2, 1.0, 0.01)
    theta_e = np.where(t < 0.5 - DT / 2, -0.5, -0.015)  # |.| within tol from k = 500
    assert m.conv_time(t, e_pos, theta_e) == pytest.approx(0.5)
    # tolerances are inclusive (<=) and configurable
    assert m.conv_time(t, np.full(n, 0.02), np.full(n, 0.02)) == 0.0
    assert m.conv_time(t, e_pos, theta_e, tol_pos=1.0, tol_theta=1.0) == 0.0
    assert m.conv_time(t, e_pos, theta_e, tol_pos=0.005) == math.inf


def test_reach_time():
    t = grid(100)
    s = np.where(np.arange(100) < 40, 0.5, 0.001)
    assert m.reach_time(t, s) == pytest.approx(40 * DT)
    assert m.reach_time(t, s, tol=1.0) == 0.0
    assert math.isnan(m.reach_time(t, np.full(100, np.nan)))


# ----------------------------------------------------------------- steady state
def test_ss_err_uses_last_fraction_only():
    n = 1000  # horizon 1 s, window t >= 0.8 s  ->  samples 800..999
    t = grid(n)
    e = np.full(n, 100.0)
    e[800:] = 0.25
    assert m.ss_err(t, e, n * DT) == pytest.approx(0.25, rel=1e-12)
    # window of the last 50 %: samples 500..999, of which 300 at 100 and 200 at 0.25
    expected = math.sqrt((300 * 100.0**2 + 200 * 0.25**2) / 500)
    assert m.ss_err(t, e, n * DT, fraction=0.5) == pytest.approx(expected, rel=1e-12)


def test_ss_err_sine_tail():
    n = 2000  # window: last 0.4 s = 2 periods of 5 Hz
    t = grid(n)
    e = np.where(t < 1.6 - DT / 2, 3.0, 0.1 * np.sin(2 * np.pi * 5.0 * t))
    assert m.ss_err(t, e, n * DT) == pytest.approx(0.1 / math.sqrt(2), rel=1e-12)


# ------------------------------------------------------------------- chattering
def square(n, half_period, amp):
    k = np.arange(n)
    return np.where((k // half_period) % 2 == 0, amp, -amp)


def test_chattering_tv_square_wave_second_half():
    n, hp, amp = 2000, 10, 0.7
    t = grid(n)
    sq = square(n, hp, amp)
    tau = np.column_stack([sq, -sq])
    # window: t >= T/2 = 1 s -> samples 1000..1999: 999 differences, 0.999 s.
    # jumps between k-1 and k for k multiple of 10 in (1000, 1999]: 1010..1990 -> 99,
    # each 2*amp in each of the 2 channels.
    jumps = len(range(1010, 2000, 10))
    assert jumps == 99
    expected = jumps * 2 * (2 * amp) / (999 * DT)
    assert m.chattering_tv(t, tau, DT) == pytest.approx(expected, rel=1e-12)


def test_chattering_tv_window_is_second_half():
    n = 2000
    t = grid(n)
    sq = square(n, 10, 1.0)
    calm_then_chatter = np.column_stack([np.where(t >= 1.0 - DT / 2, sq, 0.0), np.zeros(n)])
    chatter_then_calm = np.column_stack([np.where(t < 1.0 - DT / 2, sq, 5.0), np.zeros(n)])
    assert m.chattering_tv(t, chatter_then_calm, DT) == 0.0
    # samples 1000..1999 of sq (the step 0 -> sq at k = 1000 is outside the window)
    assert m.chattering_tv(t, calm_then_chatter, DT) == pytest.approx(99 * 2.0 / (999 * DT))


def test_chattering_tv_constant_is_zero():
    t = grid(100)
    assert m.chattering_tv(t, np.full((100, 2), 3.0), DT) == 0.0


def sines(t, *freqs_amps):
    return sum(a * np.sin(2 * np.pi * f * t) for f, a in freqs_amps)


def test_chattering_hf_mix_and_pure():
    n = 2000  # window = second half = 1 s: whole periods of 10 Hz and 200 Hz
    t = grid(n)

    def hf(x):
        return m.chattering_hf(t, np.column_stack([x, x]), DT)

    assert hf(sines(t, (10, 1.0), (200, 1.0))) == pytest.approx(0.5, abs=1e-9)
    assert hf(sines(t, (10, 1.0))) == pytest.approx(0.0, abs=1e-9)
    assert hf(sines(t, (200, 1.0))) == pytest.approx(1.0, abs=1e-9)
    # the mean is removed: an offset changes nothing
    assert hf(5.0 + sines(t, (10, 1.0), (200, 1.0))) == pytest.approx(0.5, abs=1e-9)
    # amplitude 1 at 10 Hz, 2 at 200 Hz: power share 4 / (1 + 4)
    assert hf(sines(t, (10, 1.0), (200, 2.0))) == pytest.approx(0.8, abs=1e-9)


def test_chattering_hf_channels_summed():
    n = 2000
    t = grid(n)
    tau = np.column_stack([sines(t, (10, 1.0)), sines(t, (200, 3.0))])
    assert m.chattering_hf(t, tau, DT) == pytest.approx(9.0 / 10.0, abs=1e-9)


def test_chattering_hf_cutoff_and_window():
    n = 2000
    t = grid(n)
    x = sines(t, (10, 1.0), (200, 1.0))
    tau = np.column_stack([x, x])
    assert m.chattering_hf(t, tau, DT, f_cut=5.0) == pytest.approx(1.0, abs=1e-9)
    assert m.chattering_hf(t, tau, DT, f_cut=300.0) == pytest.approx(0.0, abs=1e-9)
    # 200 Hz in the first half only, 10 Hz in the second: the window sees no HF
    y = np.where(t < 1.0 - DT / 2, sines(t, (200, 1.0)), sines(t, (10, 1.0)))
    assert m.chattering_hf(t, np.column_stack([y, y]), DT) == pytest.approx(0.0, abs=1e-9)


def test_chattering_hf_constant_is_zero_not_nan():
    t = grid(1000)
    assert m.chattering_hf(t, np.full((1000, 2), 2.5), DT) == 0.0


# ----------------------------------------------------------------------- effort
def test_energy_and_peak():
    n = 400
    tau = np.column_stack([np.full(n, 3.0), np.full(n, -4.0)])
    assert m.energy(tau, DT) == pytest.approx(25.0 * n * DT, rel=1e-12)
    tau[123, 1] = -7.5
    assert m.peak_torque(tau) == 7.5


# ------------------------------------------------------------------ adaptation
def test_drift_rate_ramp_and_constant():
    t = grid(5000)
    assert m.drift_rate(t, 3.0 * t + 2.0) == pytest.approx(3.0, rel=1e-9)
    assert m.drift_rate(t, np.full(t.size, 4.2)) == pytest.approx(0.0, abs=1e-12)


def test_drift_rate_uses_last_fraction_only():
    n = 1001  # span 1 s, window t >= 0.8 s -> samples 800..1000
    t = grid(n)
    y = np.where(np.arange(n) >= 800, 3.0 * t + 2.0, 1e3 * (1 - t) ** 2)
    assert m.drift_rate(t, y) == pytest.approx(3.0, rel=1e-9)
    y2 = np.where(np.arange(n) >= 500, -2.0 * t, 50.0)
    assert m.drift_rate(t, y2, fraction=0.5) == pytest.approx(-2.0, rel=1e-9)


# ---------------------------------------------------------------------- per run
def make_series(n=2000, sliding=True):
    t = grid(n)
    k = np.arange(n)
    x_e = np.where(k < 500, 0.3, 0.003)
    y_e = np.where(k < 500, 0.4, 0.004)  # e_pos = 0.5 then 0.005
    s = np.where(k < 200, 0.1, 0.0) if sliding else np.full(n, np.nan)
    sq = square(n, 10, 1.0)
    return {
        "t": t,
        "x_e": x_e,
        "y_e": y_e,
        "theta_e": np.where(k < 700, -0.1, 0.001),
        "s_1": s,
        "s_2": s,
        "tau_1": sq,
        "tau_2": np.zeros(n),
        "xi_0": 1.0 + t,
        "xi_1": 2.0 * t,
        "xi_2": np.full(n, 0.5),
        "d_hat": 0.25 * t + 1.0,
    }


def test_run_metrics_keys_types_and_values():
    n = 2000
    res = m.run_metrics(make_series(n), DT)
    assert tuple(res) == m.METRIC_NAMES
    assert set(m.METRIC_UNITS) == set(m.METRIC_NAMES)
    assert all(type(v) is float for v in res.values())
    assert res["iae_x"] == pytest.approx((500 * 0.3 + 1500 * 0.003) * DT)
    assert res["iae_pos"] == pytest.approx((500 * 0.5 + 1500 * 0.005) * DT)
    assert res["ise_pos"] == pytest.approx((500 * 0.25 + 1500 * 0.005**2) * DT)
    assert res["iae_theta"] == pytest.approx((700 * 0.1 + 1300 * 0.001) * DT)
    assert res["conv_time"] == pytest.approx(700 * DT)
    assert res["reach_time"] == pytest.approx(200 * DT)
    assert res["ss_err_pos"] == pytest.approx(0.005)
    assert res["chattering_tv"] == pytest.approx(99 * 2.0 / (999 * DT))
    assert res["energy"] == pytest.approx(n * DT)
    assert res["peak_torque"] == 1.0
    assert res["xi_0_final"] == pytest.approx(1.0 + (n - 1) * DT)
    assert res["xi_1_final"] == pytest.approx(2.0 * (n - 1) * DT)
    assert res["xi_2_final"] == 0.5
    assert res["xi_drift"] == pytest.approx(0.25)
    # tau_1 is a square wave of period P = 20 samples (50 Hz); the window holds 50
    # whole periods.  Its DFT lives on the odd harmonics k (50 k Hz) with
    # |c_k| proportional to 1 / sin(pi k / P); one-sided, k = 1, 3, 5, 7, 9.  Only the
    # fundamental (exactly 50 Hz) is not above f_cut = 50 Hz.
    power = {k: 1.0 / math.sin(math.pi * k / 20) ** 2 for k in (1, 3, 5, 7, 9)}
    expected_hf = 1.0 - power[1] / sum(power.values())
    assert res["chattering_hf"] == pytest.approx(expected_hf, abs=1e-9)
    assert m.run_metrics(make_series(n), DT, f_cut=40.0)["chattering_hf"] == pytest.approx(1.0)


def test_run_metrics_no_sliding_surface():
    res = m.run_metrics(make_series(sliding=False), DT)
    assert tuple(res) == m.METRIC_NAMES
    assert math.isnan(res["reach_time"])
    assert all(isinstance(v, float) for v in res.values())


def test_run_metrics_rejects_bad_series():
    s = make_series()
    del s["d_hat"]
    with pytest.raises(KeyError):
        m.run_metrics(s, DT)
    s = make_series()
    s["tau_1"] = s["tau_1"][:-1]
    with pytest.raises(ValueError):
        m.run_metrics(s, DT)
