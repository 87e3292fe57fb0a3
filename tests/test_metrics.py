"""Tests of wmr_exp.core.metrics (SPEC §6, §6.1) on signals whose answers are known in closed form.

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
def test_control_effort_and_peak():
    n = 400
    tau = np.column_stack([np.full(n, 3.0), np.full(n, -4.0)])
    assert m.control_effort(tau, DT) == pytest.approx(25.0 * n * DT, rel=1e-12)
    tau[123, 1] = -7.5
    assert m.peak_torque(tau) == 7.5


# ------------------------------------------------------------ post-transient (§6.1)
def test_peak_torque_after_the_transient_ignores_the_start_up():
    t = np.arange(0.0, 10.0, 0.01)
    tau = np.column_stack([np.where(t < 1.0, 50.0, 2.0 * np.sin(t)), np.where(t < 1.0, -40.0, -3.0)])
    assert m.peak_torque(tau) == 50.0
    assert m.peak_torque_post(t, tau, 5.0) == 3.0  # |tau_2| = 3 on W = [5, 10); the 50 N m start-up left out
    assert math.isnan(m.peak_torque_post(t, tau, 20.0))  # a run no longer than T_tr has no W


def test_a_metric_is_one_registered_function():
    from wmr_exp.core.metrics import HEADLINE, METRIC_NAMES, METRIC_UNITS, METRICS

    assert METRICS["peak_torque_post"].unit == METRIC_UNITS["peak_torque_post"] == "N·m"
    assert "peak_torque_post" in METRIC_NAMES and "peak_torque_post" not in HEADLINE
    assert METRIC_NAMES[:len(HEADLINE)] == HEADLINE  # the headline set first (metrics.parquet's columns)
    assert all(METRICS[k].title and METRICS[k].help for k in METRIC_NAMES)


def test_iae_and_peak_after_the_transient():
    n, k_tr = 10000, 5000  # T_tr = 5 s at dt = 1 ms
    t = grid(n)
    e = np.where(np.arange(n) < k_tr, 2.0, 0.004)
    e[7000] = -0.05  # the peak is of |e|
    assert m.iae_post(t, e, DT, 5.0) == pytest.approx(((n - k_tr - 1) * 0.004 + 0.05) * DT, rel=1e-12)
    assert m.peak_post(t, e, 5.0) == 0.05
    # the transient is where all of the full-horizon IAE is: 99.6 % here
    assert m.iae_post(t, e, DT, 0.0) == pytest.approx(m.iae(e, DT))
    assert math.isnan(m.iae_post(t, e, DT, 10.0)) and math.isnan(m.peak_post(t, e, 10.0))  # W empty


def highpass_gain(f, f_c=50.0, dt=DT, order=4):
    """|H(f)|^2 of the digital Butterworth high-pass (bilinear transform, pre-warped), run
    forward and backward: 1 / (1 + (tan(pi f_c dt) / tan(pi f dt))^(2 order))."""
    return 1.0 / (1.0 + (math.tan(math.pi * f_c * dt) / math.tan(math.pi * f * dt)) ** (2 * order))


def test_chatter_rms_of_a_pure_sine_on_a_smooth_torque():
    n = 10000
    t = grid(n)
    smooth = 3.0 + 0.5 * np.sin(2 * np.pi * 2.0 * t)  # 2 Hz: |H|^2 ~ 6e-12
    amp = 0.3
    chatter = amp * np.sin(2 * np.pi * 200.0 * t)
    one = np.column_stack([smooth + chatter, smooth])
    both = np.column_stack([smooth + chatter, smooth - chatter])
    assert highpass_gain(200.0) == pytest.approx(1.0, abs=2e-5)
    # RMS of the 2-vector: one wheel A / sqrt(2), both wheels A (SPEC: N m, an amount)
    assert m.chatter_rms(t, one, DT, 5.0) == pytest.approx(amp / math.sqrt(2) * highpass_gain(200.0), rel=1e-4)
    assert m.chatter_rms(t, both, DT, 5.0) == pytest.approx(amp * highpass_gain(200.0), rel=1e-4)
    # 100 Hz: |H|^2 = 0.996 exactly as the filter's closed form says
    at100 = np.column_stack([smooth + amp * np.sin(2 * np.pi * 100.0 * t)] * 2)
    assert m.chatter_rms(t, at100, DT, 5.0) == pytest.approx(amp * highpass_gain(100.0), rel=1e-3)
    # below the cut-off: 20 Hz is attenuated by |H|^2 = 6e-4, the smooth part to nothing
    at20 = np.column_stack([smooth + amp * np.sin(2 * np.pi * 20.0 * t), smooth])
    assert m.chatter_rms(t, at20, DT, 5.0) < 1e-3 * amp
    assert m.chatter_rms(t, np.column_stack([smooth, smooth]), DT, 5.0) < 1e-4
    # the amount scales with the amplitude (a share would not): the filter is linear
    assert m.chatter_rms(t, 10 * one, DT, 5.0) == pytest.approx(10 * m.chatter_rms(t, one, DT, 5.0), rel=1e-12)
    assert m.chattering_hf(t, 10 * one, DT) == pytest.approx(m.chattering_hf(t, one, DT), rel=1e-12)
    # the cut-off is configurable: at 300 Hz, 200 Hz is below it
    assert m.chatter_rms(t, one, DT, 5.0, f_cut=300.0) < 0.1 * amp
    with pytest.raises(ValueError):
        m.chatter_rms(t, one, DT, 5.0, f_cut=500.0)  # the Nyquist rate


def test_chatter_rms_only_sees_the_window():
    n = 10000
    t = grid(n)
    early = np.where(t < 5.0 - DT / 2, np.sin(2 * np.pi * 200.0 * t), 0.0)
    assert m.chatter_rms(t, np.column_stack([early, early]), DT, 5.0) == pytest.approx(0.0, abs=1e-12)
    assert m.chatter_rms(t, np.column_stack([early, early]), DT, 0.0) > 0.3


def test_switch_rate_square_wave_alternation_and_sine():
    n, k_tr = 10000, 5000
    t = grid(n)
    duration = (n - k_tr - 1) * DT  # (N_W - 1) dt
    # a square wave with edges every 25 samples: within W the differences are 0 but at
    # the edges, which alternate in sign: edges - 1 sign changes
    sq = square(n, 25, 1.0)
    edges = len([k for k in range(k_tr + 1, n) if k % 25 == 0])
    assert m.switch_rate(t, np.column_stack([sq, sq]), DT, 5.0) == pytest.approx((edges - 1) / duration)
    # every-sample alternation: N_W - 2 changes, i.e. ~1/dt
    alt = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    assert m.switch_rate(t, np.column_stack([alt, alt]), DT, 5.0) == pytest.approx((n - k_tr - 2) / duration)
    # mean of the wheels: a constant wheel switches never
    assert m.switch_rate(t, np.column_stack([alt, np.full(n, 2.0)]), DT, 5.0) == pytest.approx(
        0.5 * (n - k_tr - 2) / duration)
    # a sine of f Hz changes direction 2 f times a second
    sine = np.sin(2 * np.pi * 37.0 * t + 0.1)
    assert m.switch_rate(t, np.column_stack([sine, sine]), DT, 5.0) == pytest.approx(2 * 37.0, abs=1.0 / duration)
    # a clipped (held) torque does not switch
    assert m.switch_rate(t, np.column_stack([np.clip(10 * sine, -1, 1)] * 2), DT, 5.0) == pytest.approx(
        2 * 37.0, abs=1.0 / duration)


def test_onset_peak_and_recovery_of_a_known_bump():
    n, t_on, d = 30000, 10.0, 2.0  # a half-sine bump of height P and length d after t_on
    t = grid(n)
    base, p = 0.001, 0.1
    x = t - t_on
    e = np.where((x >= -DT / 2) & (x <= d + DT / 2), base + p * np.sin(np.pi * np.clip(x, 0, d) / d), base)
    peak, rec = m.onset_response(t, e, t_on, 5.0, 0.02)
    assert peak == pytest.approx(p, rel=1e-12)  # the top of the bump is on the grid (t_on + d/2)
    # e <= 0.02 from where the descending side crosses it: x* = d - (d / pi) asin(0.019 / p)
    x_star = d - d / math.pi * math.asin((0.02 - base) / p)
    assert rec == pytest.approx(math.ceil(x_star / DT) * DT, abs=1e-9)
    # a larger bump after the onset window does not count in the peak, but delays recovery
    e2 = e.copy()
    e2[(t > t_on + 6.0) & (t < t_on + 6.5)] = 0.5
    peak2, rec2 = m.onset_response(t, e2, t_on, 5.0, 0.02)
    assert peak2 == pytest.approx(p, rel=1e-12) and rec2 == pytest.approx(6.5, abs=1.5 * DT)
    # peaks are measured from e_pos(t_on)
    assert m.onset_response(t, e + 0.3, t_on, 5.0, 0.02)[0] == pytest.approx(p, rel=1e-9)
    # never back within the tolerance: inf; no onset, or after the run: NaN
    assert m.onset_response(t, e + 0.3, t_on, 5.0, 0.02)[1] == math.inf
    assert all(math.isnan(v) for v in m.onset_response(t, e, None, 5.0, 0.02))
    assert all(math.isnan(v) for v in m.onset_response(t, e, 40.0, 5.0, 0.02))


def test_sliding_variables_after_the_transient():
    n = 10000
    t = grid(n)
    k = np.arange(n)
    s1 = np.where(k < 5000, 3.0, np.where(k % 2 == 0, 0.005, -0.02))  # half the samples within 0.01
    s2 = np.where(k < 5000, -1.0, 0.001)
    assert m.s_max_post(t, s1, 5.0) == 0.02
    assert m.s_max_post(t, s2, 5.0) == 0.001
    assert m.s_band_frac(t, s1, s2, 5.0, 0.01) == pytest.approx(0.5)
    assert m.s_band_frac(t, s2, s2, 5.0, 0.01) == 1.0
    assert m.s_band_frac(t, s1, s2, 0.0, 0.01) == pytest.approx(0.25)
    nan = np.full(n, np.nan)
    assert math.isnan(m.s_max_post(t, nan, 5.0)) and math.isnan(m.s_band_frac(t, nan, nan, 5.0, 0.01))


# ------------------------------------------------------------------ adaptation
def test_xi_rates_and_drift_on_the_estimates():
    n = 20000  # T = 20 s, second half t >= 10 s
    t = grid(n)
    slopes = np.array([0.3, -0.4, 1.2])
    first = np.column_stack([np.sin(t), 5 * t, np.full(n, 9.0)])  # anything in the first half
    xi = np.where((t >= 10.0 - DT / 2)[:, None], 1.0 + slopes * (t[:, None] - 10.0), first)
    assert m.xi_rates(t, xi, DT) == pytest.approx(tuple(slopes), rel=1e-9)
    assert m.xi_drift(t, xi, DT) == pytest.approx(math.sqrt(0.3**2 + 0.4**2 + 1.2**2), rel=1e-9)  # = 1.3
    still = np.where((t >= 10.0 - DT / 2)[:, None], 2.0, first)
    assert m.xi_drift(t, still, DT) == 0.0 and m.xi_rates(t, still, DT) == (0.0, 0.0, 0.0)


def test_ls_slope_ramp_and_constant():
    t = grid(5000)
    assert m.ls_slope(t, 3.0 * t + 2.0) == pytest.approx(3.0, rel=1e-9)
    assert m.ls_slope(t, np.full(t.size, 4.2)) == pytest.approx(0.0, abs=1e-12)


# ----------------------------------------------------------------------- lost
def test_lost_time():
    n = 10000  # T = 10 s, the last 10 %: t >= 9 s
    t = grid(n)
    e = np.where(t < 4.0 - DT / 2, 0.01, 0.8)  # drifts off at 4 s and never comes back
    assert m.lost_time(t, e, n * DT, 0.5) == pytest.approx(4.0)
    e[9500] = 0.4  # one sample within 0.5 m in the last 10 %: still tracking
    assert m.lost_time(t, e, n * DT, 0.5) == math.inf
    e[9500] = 0.8
    e[8000] = 0.4  # back for a moment before the last 10 %: lost from just after it
    assert m.lost_time(t, e, n * DT, 0.5) == pytest.approx(8.001)
    assert m.lost_time(t, e, n * DT, 1.0) == math.inf


# ---------------------------------------------------------------------- per run
def make_series(n=10000, sliding=True):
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
    }


def test_run_metrics_keys_types_and_values():
    n = 10000
    res = m.run_metrics(make_series(n), DT)
    assert tuple(res) == m.METRIC_NAMES
    assert set(m.METRIC_UNITS) == set(m.METRIC_NAMES)
    assert set(m.HEADLINE) <= set(m.METRIC_NAMES)
    assert all(type(v) is float for v in res.values())
    assert res["iae_x"] == pytest.approx((500 * 0.3 + 9500 * 0.003) * DT)
    assert res["iae_pos"] == pytest.approx((500 * 0.5 + 9500 * 0.005) * DT)
    assert res["iae_pos_post"] == pytest.approx(5000 * 0.005 * DT)
    assert res["peak_err_post"] == pytest.approx(0.005)
    assert res["ise_pos"] == pytest.approx((500 * 0.25 + 9500 * 0.005**2) * DT)
    assert res["iae_theta"] == pytest.approx((700 * 0.1 + 9300 * 0.001) * DT)
    assert res["conv_time"] == pytest.approx(700 * DT)
    assert res["reach_time"] == pytest.approx(200 * DT)
    assert res["ss_err_pos"] == pytest.approx(0.005)
    # second half: samples 5000..9999, jumps at multiples of 10 in (5000, 9999]: 499 of 2
    assert res["chattering_tv"] == pytest.approx(499 * 2.0 / (4999 * DT))
    assert res["switch_rate"] == pytest.approx(0.5 * 498 / (4999 * DT))  # tau_2 = 0 never switches
    assert res["control_effort"] == pytest.approx(n * DT)
    assert res["peak_torque"] == 1.0
    assert res["s1_max_post"] == 0.0 and res["s_band_frac"] == 1.0
    assert res["xi_0_final"] == pytest.approx(1.0 + (n - 1) * DT)
    assert res["xi_1_final"] == pytest.approx(2.0 * (n - 1) * DT)
    assert res["xi_2_final"] == 0.5
    assert res["xi_drift"] == pytest.approx(math.sqrt(5.0))  # slopes (1, 2, 0)
    assert (res["xi_0_rate"], res["xi_1_rate"], res["xi_2_rate"]) == pytest.approx((1.0, 2.0, 0.0))
    assert res["t_diverge"] == math.inf
    assert math.isnan(res["onset_peak"]) and math.isnan(res["recovery_time"])  # no onset
    # the square wave (50 Hz fundamental) is chattering above 50 Hz only in its odd harmonics
    power = {k: 1.0 / math.sin(math.pi * k / 20) ** 2 for k in (1, 3, 5, 7, 9)}
    assert res["chattering_hf"] == pytest.approx(1.0 - power[1] / sum(power.values()), abs=1e-9)
    assert m.run_metrics(make_series(n), DT, hf_cutoff_hz=40.0)["chattering_hf"] == pytest.approx(1.0)
    # an onset: the earliest one counts; the error is flat there, so the peak is 0
    on = m.run_metrics(make_series(n), DT, onsets=[8.0, 6.0])
    assert on["onset_peak"] == 0.0 and on["recovery_time"] == 0.0
    assert m.run_metrics(make_series(n), DT, t_transient=2.0)["iae_pos_post"] == pytest.approx(8000 * 0.005 * DT)


def test_run_metrics_lost():
    s = make_series()
    s["x_e"] = np.where(s["t"] < 3.0 - DT / 2, 0.0, 0.6)
    s["y_e"] = np.zeros_like(s["t"])
    res = m.run_metrics(s, DT)
    assert res["t_diverge"] == pytest.approx(3.0)
    assert m.run_metrics(s, DT, lost_pos=0.7)["t_diverge"] == math.inf
    # a horizon no longer than the transient: no time to converge, so never lost
    assert m.run_metrics(s, DT, t_transient=s["t"].size * DT)["t_diverge"] == math.inf
    assert m.run_metrics(s, DT, t_transient=s["t"].size * DT - 1.0)["t_diverge"] == pytest.approx(3.0)


def test_run_metrics_no_sliding_surface():
    res = m.run_metrics(make_series(sliding=False), DT)
    assert tuple(res) == m.METRIC_NAMES
    for k in ("reach_time", "s1_max_post", "s2_max_post", "s_band_frac"):
        assert math.isnan(res[k]), k
    assert all(isinstance(v, float) for v in res.values())


def test_run_metrics_rejects_bad_series():
    s = make_series()
    del s["xi_2"]
    with pytest.raises(KeyError):
        m.run_metrics(s, DT)
    s = make_series()
    s["tau_1"] = s["tau_1"][:-1]
    with pytest.raises(ValueError):
        m.run_metrics(s, DT)


def test_diverged_metrics():
    res = m.diverged_metrics(12.5)
    assert tuple(res) == m.METRIC_NAMES and res["t_diverge"] == 12.5
    assert all(math.isnan(v) for k, v in res.items() if k != "t_diverge")
