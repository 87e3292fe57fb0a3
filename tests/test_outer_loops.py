"""Tests of the kinematic (outer) loops: the paper's (15) and Kanayama 1991, their exact
time derivatives (needed by the torque loop as mu_c'), and the Lyapunov function (28)/(30).

* Values of (15) and of Kanayama's law are compared with formulas written here from the
  paper / SPEC §2, §4.
* The exact derivative is compared with a central finite difference of (v_c, omega_c)
  along the exact motion: the errors move by (7) and the reference by its own
  derivatives. With h = 1e-6 the truncation error is ~h^2 |f'''| ~ 1e-12 and the rounding
  error ~eps |f| / h ~ 1e-10, so a 1e-6 relative tolerance is wide yet catches any wrong
  term, sign or factor (those are O(1) relative).
* Along simulated runs the recorded mu_c' is compared with np.gradient of the recorded
  mu_c, and V2 (28) is checked to be non-increasing under the ideal inner loop, with
  the rate (30).
"""

import math

import numpy as np
import pytest

from wmr_exp.experiment.runner import run
from wmr_exp.core.controllers.kanayama import kanayama_outer
from wmr_exp.core.jit import compiled
from wmr_exp.core.controllers.paper_kinematic import lyapunov_v2, paper_outer
from wmr_exp.core.trajectories import Circle, FigureEight, Sinusoid

DT = 1e-3
H = 1e-6


# ------------------------------------------------------------------ independent formulas
def paper_15(x_e, y_e, th_e, v_r, dv_r, w_r, k1, k2):
    """(15) with delta = -arctan(v_r y_e), thb = theta_e - delta (SPEC §2)."""
    delta = -math.atan(v_r * y_e)
    thb = th_e - delta
    dd_dy = -v_r / (1.0 + (v_r * y_e) ** 2)
    dd_dv = -y_e / (1.0 + (v_r * y_e) ** 2)
    w_c = (2.0 * y_e * v_r * math.cos(delta + thb / 2) - dd_dv * dv_r - dd_dy * v_r * math.sin(th_e)
           + k2 * math.sin(thb / 2) + w_r)
    v_c = v_r * math.cos(th_e) + dd_dy * math.sin(thb / 2) * w_c + k1 * x_e
    return v_c, w_c


def kanayama_law(x_e, y_e, th_e, v_r, w_r, k_x, k_y, k_th):
    """Kanayama et al. 1991 (SPEC §4)."""
    return v_r * math.cos(th_e) + k_x * x_e, w_r + v_r * (k_y * y_e + k_th * math.sin(th_e))


def random_points(n, seed):
    """Random errors, measured velocities, reference values (with nonzero v_r', v_r'',
    omega_r') and gains."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield dict(
            x_e=rng.uniform(-2, 2), y_e=rng.uniform(-2, 2), th_e=rng.uniform(-3, 3),
            v=rng.uniform(-3, 3), w=rng.uniform(-3, 3),
            v_r=rng.uniform(0.2, 3), dv_r=rng.uniform(-2, 2), ddv_r=rng.uniform(-2, 2),
            w_r=rng.uniform(-2, 2), dw_r=rng.uniform(-2, 2),
            k=rng.uniform(0.3, 3, 3),
        )


def moved(p, h):
    """Errors and reference after time h along the motion, to first order in h (the
    second-order terms cancel in a central difference): errors by (7) with the measured
    (v, omega), reference by its derivatives."""
    x_e, y_e, th_e, v, w, v_r = p["x_e"], p["y_e"], p["th_e"], p["v"], p["w"], p["v_r"]
    dx_e = y_e * w + v_r * math.cos(th_e) - v      # (7)
    dy_e = -x_e * w + v_r * math.sin(th_e)
    dth_e = p["w_r"] - w
    return dict(x_e=x_e + h * dx_e, y_e=y_e + h * dy_e, th_e=th_e + h * dth_e,
                v_r=v_r + h * p["dv_r"], dv_r=p["dv_r"] + h * p["ddv_r"], w_r=p["w_r"] + h * p["dw_r"])


# ------------------------------------------------------------------ (15): values
@pytest.mark.parametrize("fn", [compiled(paper_outer), paper_outer.py_func])
def test_paper_outer_values_match_15(fn):
    for p in random_points(100, seed=1):
        k1, k2 = p["k"][:2]
        got = fn(p["x_e"], p["y_e"], p["th_e"], p["v"], p["w"], p["v_r"], p["dv_r"], p["ddv_r"],
                 p["w_r"], p["dw_r"], k1, k2)
        assert got[:2] == pytest.approx(paper_15(p["x_e"], p["y_e"], p["th_e"], p["v_r"], p["dv_r"],
                                                 p["w_r"], k1, k2), rel=1e-12, abs=1e-12)


def test_paper_outer_at_zero_error_is_feedforward():
    """On the reference (all errors 0) (15) gives mu_c = mu_r, and with mu = mu_r and a
    constant reference twist mu_c' = 0."""
    v_c, w_c, dv_c, dw_c = paper_outer.py_func(0.0, 0.0, 0.0, 2.0, 1.0, 2.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0)
    assert (v_c, w_c, dv_c, dw_c) == pytest.approx((2.0, 1.0, 0.0, 0.0), abs=1e-15)
    # with a changing reference speed only the v_r' feed-forward appears in mu_c'
    v_c, w_c, dv_c, dw_c = paper_outer.py_func(0.0, 0.0, 0.0, 2.0, 1.0, 2.0, 0.3, 0.0, 1.0, 0.7, 1.0, 1.0)
    assert (v_c, w_c) == pytest.approx((2.0, 1.0), abs=1e-15)
    assert dw_c == pytest.approx(0.7, abs=1e-15)
    assert dv_c == pytest.approx(0.3, abs=1e-15)


@pytest.mark.parametrize("fn", [compiled(kanayama_outer), kanayama_outer.py_func])
def test_kanayama_values(fn):
    for p in random_points(100, seed=2):
        kx, ky, kth = p["k"]
        got = fn(p["x_e"], p["y_e"], p["th_e"], p["v"], p["w"], p["v_r"], p["dv_r"], p["w_r"], p["dw_r"],
                 kx, ky, kth)
        assert got[:2] == pytest.approx(kanayama_law(p["x_e"], p["y_e"], p["th_e"], p["v_r"], p["w_r"],
                                                     kx, ky, kth), rel=1e-12, abs=1e-12)


# ------------------------------------------------------------------ exact derivative vs FD
@pytest.mark.parametrize("fn", [compiled(paper_outer), paper_outer.py_func])
def test_paper_outer_derivative_vs_finite_difference(fn):
    for p in random_points(200, seed=3):
        k1, k2 = p["k"][:2]
        _, _, dv_c, dw_c = fn(p["x_e"], p["y_e"], p["th_e"], p["v"], p["w"], p["v_r"], p["dv_r"],
                              p["ddv_r"], p["w_r"], p["dw_r"], k1, k2)
        fp, fm = moved(p, H), moved(p, -H)
        up = paper_15(fp["x_e"], fp["y_e"], fp["th_e"], fp["v_r"], fp["dv_r"], fp["w_r"], k1, k2)
        um = paper_15(fm["x_e"], fm["y_e"], fm["th_e"], fm["v_r"], fm["dv_r"], fm["w_r"], k1, k2)
        fd = ((up[0] - um[0]) / (2 * H), (up[1] - um[1]) / (2 * H))
        assert dv_c == pytest.approx(fd[0], rel=1e-6, abs=1e-6)
        assert dw_c == pytest.approx(fd[1], rel=1e-6, abs=1e-6)


@pytest.mark.parametrize("fn", [compiled(kanayama_outer), kanayama_outer.py_func])
def test_kanayama_derivative_vs_finite_difference(fn):
    for p in random_points(200, seed=4):
        kx, ky, kth = p["k"]
        _, _, dv_c, dw_c = fn(p["x_e"], p["y_e"], p["th_e"], p["v"], p["w"], p["v_r"], p["dv_r"],
                              p["w_r"], p["dw_r"], kx, ky, kth)
        fp, fm = moved(p, H), moved(p, -H)
        up = kanayama_law(fp["x_e"], fp["y_e"], fp["th_e"], fp["v_r"], fp["w_r"], kx, ky, kth)
        um = kanayama_law(fm["x_e"], fm["y_e"], fm["th_e"], fm["v_r"], fm["w_r"], kx, ky, kth)
        assert dv_c == pytest.approx((up[0] - um[0]) / (2 * H), rel=1e-6, abs=1e-6)
        assert dw_c == pytest.approx((up[1] - um[1]) / (2 * H), rel=1e-6, abs=1e-6)


# ------------------------------------------------------------------ mu_c' along simulated runs
# Under the zero-order hold the torque, hence (v', omega'), jumps at every sample; mu_c is a
# function of the posture errors and the reference only, so it is C^1 in t while mu_c'' jumps
# at the samples. A central difference of such a signal has an error (dt/4) |jump of mu_c''|
# at each sample, i.e. O(dt) = 1e-3 relative (observed: <= 7e-5 in relative L2 norm), while a
# wrong term of mu_c' is O(1) relative. np.gradient's one-sided end points (first-order) are
# left out. The bounds: relative L2 error <= 1e-3 and median absolute error <= 1e-3 * max|mu_c'|.
@pytest.mark.parametrize("extra", [
    [],                                                  # the paper's circle
    ["trajectory=sinusoid"],                             # time-varying v_r, omega_r
    ["trajectory=figure_eight"],
    ["controller/inner=ideal"],                          # mu = mu_c: the derivative along (7) with mu_c
    ["controller=kanayama_only", "trajectory=figure_eight"],
])
def test_recorded_mu_c_dot_is_the_time_derivative(extra):
    r = run(["sim.duration=5", *extra])
    assert r.status == "ok"
    ts = r.timeseries
    for val, der in (("v_c", "dv_c"), ("omega_c", "domega_c")):
        g = np.gradient(ts[val].to_numpy(), DT)[1:-1]
        e = ts[der].to_numpy()[1:-1]
        rel_l2 = np.linalg.norm(g - e) / np.linalg.norm(e)
        assert rel_l2 < 1e-3, (val, rel_l2)
        assert np.median(np.abs(g - e)) < 1e-3 * np.abs(e).max(), val


# ------------------------------------------------------------------ Lyapunov V2 (28), (30)
def v2_own(x_e, y_e, th_e, v_r):
    """(28): thb = theta_e - delta = theta_e + arctan(v_r y_e)."""
    thb = th_e + np.arctan(v_r * y_e)
    return 0.5 * x_e**2 + 0.5 * y_e**2 + 2.0 * (1.0 - np.cos(thb / 2))


TRAJ = {"circle": Circle, "sinusoid": Sinusoid, "figure_eight": FigureEight}


@pytest.mark.parametrize("traj", sorted(TRAJ))
def test_lyapunov_v2_decreases_with_ideal_inner_loop(traj):
    r = run(["controller/inner=ideal", "sim.duration=10", f"trajectory={traj}"])
    assert r.status == "ok"
    ts = r.timeseries
    params = {k: v for k, v in r.config_dict["trajectory"].items() if k != "kind"}
    ref = TRAJ[traj](**params).evaluate(ts["t"].to_numpy())
    # the run's reference is the trajectory's (sanity: v_r is taken from the right curve)
    assert np.allclose(ts["x_ref"], ref.x_r, atol=1e-12) and np.allclose(ts["y_ref"], ref.y_r, atol=1e-12)
    x_e, y_e, th_e, v_r = (ts["x_e"].to_numpy(), ts["y_e"].to_numpy(), ts["theta_e"].to_numpy(), ref.v_r)
    v2 = v2_own(x_e, y_e, th_e, v_r)
    v2_lib = np.array([lyapunov_v2.py_func(a, b, c, d) for a, b, c, d in zip(x_e, y_e, th_e, v_r)])
    assert np.allclose(v2_lib, v2, rtol=1e-12, atol=1e-15)
    assert v2[0] > 0.1
    # non-increasing at every sample (up to rounding) and decayed by a large factor
    assert np.diff(v2).max() <= 1e-12 * v2[0]
    assert v2[-1] < 1e-6 * v2[0]

    # (30): V2' = -k1 x_e^2 - y_e v_r sin(arctan(y_e v_r)) - k2 sin^2(thb/2), k1 = k2 = 1.
    # The ideal loop makes the closed loop a smooth ODE (mu_c is re-evaluated at each RK4
    # stage), so the central difference is O(dt^2) accurate: observed error ~3e-6 of max|V2'|.
    thb = th_e + np.arctan(v_r * y_e)
    rate = -x_e**2 - y_e * v_r * np.sin(np.arctan(y_e * v_r)) - np.sin(thb / 2) ** 2
    g = np.gradient(v2, DT)[1:-1]
    err = np.abs(g - rate[1:-1])
    assert err.max() <= 1e-4 * np.abs(rate).max()
    assert np.linalg.norm(g - rate[1:-1]) <= 1e-4 * np.linalg.norm(rate[1:-1])
    assert np.all(rate <= 0.0)
