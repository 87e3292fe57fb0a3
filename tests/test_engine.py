"""End-to-end tests of the compiled engine through ``wmr_exp.experiment.runner.run``.

* Agreement with the independent plain-numpy implementation in
  benchmarks/baseline_numpy.py (same SPEC §1-§3 conventions) at every sample.
* Convergence of the paper preset and of the ablation presets.
* Closed-form cases: starting exactly on the reference.
* Determinism of the seeded disturbances, divergence handling, and that the plant-side
  disturbances (parameter mismatch, payload, saturation) really act on the plant.
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from wmr_exp.experiment.runner import run
from wmr_exp.core.metrics import METRIC_NAMES

ROOT = Path(__file__).resolve().parents[1]
DT = 1e-3
ON_CIRCLE = "plant.q0=[1,2,1.0471975511965976]"   # q0 = q_r(0) = (1, 2, pi/3)
SERIES = ("x", "y", "theta", "tau_1", "tau_2", "xi_0", "xi_1", "xi_2", "s_1", "s_2", "v_c", "omega_c")


def load_baseline():
    spec = importlib.util.spec_from_file_location("baseline_numpy", ROOT / "benchmarks" / "baseline_numpy.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def baseline():
    return load_baseline()


def col(r, name):
    return r.timeseries[name].to_numpy()


# ------------------------------------------------------------------ independent baseline
@pytest.mark.parametrize("overrides, kwargs", [
    ([], dict(mu_c_dot="exact")),
    (["sim.mu_c_dot=backward"], dict(mu_c_dot="backward")),
    # disturbance=constant: F = 1 N, T = 0.5 N m from t = 0
    (["disturbance=constant"], dict(mu_c_dot="exact", tau_d=(1.0, 0.5))),
])
def test_paper_preset_matches_numpy_baseline(baseline, overrides, kwargs):
    ref = baseline.simulate_baseline(duration=3.0, **kwargs)
    r = run(["sim.duration=3", *overrides])
    assert r.status == "ok"
    assert len(r.timeseries) == len(ref["t"]) == 3000
    assert np.array_equal(col(r, "t"), ref["t"]) or np.allclose(col(r, "t"), ref["t"], rtol=0, atol=1e-12)
    for name in SERIES + ("dv_c", "domega_c"):
        got, want = col(r, name), ref[name]
        tol = 1e-9 * max(1.0, np.abs(want).max())
        assert np.abs(got - want).max() <= tol, name
    if "tau_d" in kwargs:  # the applied disturbance is recorded
        assert np.all(col(r, "d_1") == 1.0) and np.all(col(r, "d_2") == 0.5)


def test_backward_mu_c_dot_is_a_backward_difference():
    r = run(["sim.mu_c_dot=backward", "sim.duration=1"])
    for val, der in (("v_c", "dv_c"), ("omega_c", "domega_c")):
        v, d = col(r, val), col(r, der)
        assert d[0] == 0.0
        assert np.allclose(d[1:], np.diff(v) / DT, rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ convergence
def test_paper_converges_on_circle():
    r = run([])
    m = r.metrics
    assert r.status == "ok"
    assert math.isfinite(m["reach_time"]) and math.isfinite(m["conv_time"])
    assert m["conv_time"] < 10.0
    assert m["ss_err_pos"] < 1e-3
    # conv_time is what it says: from then on the tolerances (0.02 m, 0.02 rad) hold
    t = col(r, "t")
    after = t >= m["conv_time"] - 1e-12
    e_pos = np.hypot(col(r, "x_e"), col(r, "y_e"))
    assert e_pos[after].max() <= 0.02 and np.abs(col(r, "theta_e")[after]).max() <= 0.02
    assert e_pos[~after].size > 0 and (e_pos[~after][-1] > 0.02 or abs(col(r, "theta_e")[~after][-1]) > 0.02)


# trajectory=line does NOT converge under controller=paper within 20 s: with plain
# adaptation (22) xi_1' = ||s|| ||q||, and on a straight line ||q|| grows linearly with t,
# so d_hat = xi_0 + xi_1 ||q|| + ... grows without bound (~1.6e3 at 20 s); the d_hat sgn(s)
# term then chatters so hard that the errors grow again (e_pos ~ 0.02 m at t = 20 s,
# conv_time = inf). With the dead-zone adaptation the line converges (tested below).
@pytest.mark.parametrize("traj", ["circle", "sinusoid", "figure_eight"])
def test_paper_converges_on_trajectories(traj):
    r = run([f"trajectory={traj}"])
    assert r.status == "ok"
    assert r.metrics["conv_time"] < 10.0
    assert r.metrics["ss_err_pos"] < 1e-3


def test_line_converges_with_deadzone_but_not_with_plain_adaptation():
    plain = run(["trajectory=line"])
    dz = run(["trajectory=line", "controller=paper_deadzone"])
    assert plain.status == dz.status == "ok"
    assert dz.metrics["conv_time"] < 10.0 and dz.metrics["ss_err_pos"] < 1e-3
    # documents the plain-adaptation drift: d_hat keeps growing along the line
    d_hat = col(plain, "d_hat")
    assert d_hat[-1] > 100.0 * d_hat[len(d_hat) // 2]
    assert math.isinf(plain.metrics["conv_time"])


@pytest.mark.parametrize("controller", ["paper", "paper_deadzone", "no_adapt", "kanayama_only", "classic_smc"])
def test_every_preset_converges_on_circle(controller):
    r = run([f"controller={controller}"])
    assert r.status == "ok"
    assert math.isfinite(r.metrics["conv_time"]) and r.metrics["conv_time"] < 10.0
    assert r.metrics["ss_err_pos"] < 1e-3


# ------------------------------------------------------------------ closed-form cases
def test_ideal_loop_on_the_reference_follows_the_circle():
    """mu = mu_c and q(0) = q_r(0): (15) gives mu_c = (v_r, omega_r) at zero error, so the
    robot runs the circle of radius v_r/omega_r = 2 m about (1 - 2 sin(pi/3), 2 + 2 cos(pi/3))."""
    r = run(["controller/inner=ideal", ON_CIRCLE, "sim.duration=10"])
    assert r.status == "ok"
    for e in ("x_e", "y_e", "theta_e"):
        assert np.abs(col(r, e)).max() < 1e-9
    t = col(r, "t")
    cx, cy = 1.0 - 2.0 * math.sin(math.pi / 3), 2.0 + 2.0 * math.cos(math.pi / 3)
    x, y = col(r, "x"), col(r, "y")
    assert np.abs(np.hypot(x - cx, y - cy) - 2.0).max() < 1e-9
    th = math.pi / 3 + t  # theta_r(t) = pi/3 + omega_r t
    assert np.abs(x - (cx + 2.0 * np.sin(th))).max() < 1e-9
    assert np.abs(y - (cy - 2.0 * np.cos(th))).max() < 1e-9
    assert np.abs(col(r, "theta") - th).max() < 1e-9
    assert np.allclose(col(r, "v"), 2.0, atol=1e-9) and np.allclose(col(r, "omega"), 1.0, atol=1e-9)


@pytest.mark.parametrize("overrides, v0, w0", [
    # Kanayama + plain velocity loop on the straight line, starting on it at mu0 = (v_r, 0)
    (["controller=kanayama_only", "trajectory=line", "plant.mu0=[2,0]"], 2.0, 0.0),
    # the same controller on the circle, starting on it at mu0 = (v_r, omega_r)
    (["controller=kanayama_only", "plant.mu0=[2,1]"], 2.0, 1.0),
])
def test_on_reference_with_matching_velocity_needs_no_torque(overrides, v0, w0):
    """The reduced dynamics mu' = M^-1 B tau have no velocity-dependent terms, so a robot
    already on the reference with mu = mu_r keeps tracking with tau = 0: mu_e = 0 and
    mu_c' = 0 (constant reference twist), and the velocity loop has no other term."""
    r = run([ON_CIRCLE, "sim.duration=10", *overrides])
    assert r.status == "ok"
    assert np.abs(col(r, "tau_1")).max() < 1e-9 and np.abs(col(r, "tau_2")).max() < 1e-9
    for e in ("x_e", "y_e", "theta_e"):
        assert np.abs(col(r, e)).max() < 1e-9
    assert np.allclose(col(r, "v"), v0, atol=1e-9) and np.allclose(col(r, "omega"), w0, atol=1e-9)
    t = col(r, "t")
    if w0 == 0.0:  # the line x = 1 + 2 t cos(pi/3), y = 2 + 2 t sin(pi/3)
        assert np.abs(col(r, "x") - (1.0 + 2.0 * t * math.cos(math.pi / 3))).max() < 1e-9
        assert np.abs(col(r, "y") - (2.0 + 2.0 * t * math.sin(math.pi / 3))).max() < 1e-9


def test_paper_on_reference_stays_on_reference():
    """ASMC on the reference with mu0 = mu_r: mu_e(0) = 0, s = 0 and mu_c' = 0, so tau = 0
    exactly at first. The term beta2 sig^0.5(mu_e) is not Lipschitz at 0, so rounding-level
    mu_e is amplified into the sampled controller's chattering band: forward Euler of
    e' = -beta2 sig^0.5(e) settles at |e| ~ (beta2 dt)^2 = 1e-6, i.e. an acceleration
    ~beta2 sqrt(1e-6) = 1e-3 m/s^2 and a torque ~r m 1e-3 / 2 = 1e-4 N m; the errors stay tiny."""
    r = run([ON_CIRCLE, "plant.mu0=[2,1]", "sim.duration=5"])
    assert r.status == "ok"
    for e in ("x_e", "y_e", "theta_e"):
        assert np.abs(col(r, e)).max() < 1e-8
    assert col(r, "tau_1")[0] == 0.0 and col(r, "tau_2")[0] == 0.0
    assert np.abs(col(r, "tau_1")).max() < 1e-3 and np.abs(col(r, "tau_2")).max() < 1e-3


def test_first_step_acceleration_and_parameter_mismatch_scale():
    """From rest the first RK4 step sees a constant right-hand side in (v, omega) (no
    disturbance, tau held), so v(dt) = dt (tau_1 + tau_2) / (r m) and
    omega(dt) = dt b (tau_1 - tau_2) / (r I) exactly; given true-parameter scales divide them."""
    nom = run(["sim.duration=0.01"])
    tau1, tau2 = col(nom, "tau_1")[0], col(nom, "tau_2")[0]
    m, inertia, b, r_ = 4.0, 2.5, 0.25, 0.05
    assert col(nom, "v")[1] == pytest.approx(DT * (tau1 + tau2) / (r_ * m), rel=1e-12)
    assert col(nom, "omega")[1] == pytest.approx(DT * b * (tau1 - tau2) / (r_ * inertia), rel=1e-12)
    mis = run(["sim.duration=0.01", "disturbance=param_mismatch", "disturbance.param_mismatch.m_scale=1.5",
               "disturbance.param_mismatch.I_scale=0.8", "disturbance.param_mismatch.r_scale=1.1"])
    assert mis.sim.drawn == pytest.approx({"param_mismatch_m_scale": 1.5, "param_mismatch_I_scale": 0.8,
                                           "param_mismatch_r_scale": 1.1})
    assert col(mis, "tau_1")[0] == tau1 and col(mis, "tau_2")[0] == tau2  # same nominal controller
    assert col(mis, "v")[1] == pytest.approx(col(nom, "v")[1] / (1.5 * 1.1), rel=1e-12)
    assert col(mis, "omega")[1] == pytest.approx(col(nom, "omega")[1] / (0.8 * 1.1), rel=1e-12)


# ------------------------------------------------------------------ determinism
NOISY = "disturbance=[random,measurement_noise]"


def series_equal(a, b):
    return set(a.timeseries) == set(b.timeseries) and all(
        np.array_equal(col(a, k), col(b, k), equal_nan=True) for k in a.timeseries)


def test_seeded_runs_are_bit_identical():
    a = run([NOISY, "sim.duration=5"])
    b = run([NOISY, "sim.duration=5"])
    assert set(a.config_dict["disturbance"]) == {"random", "measurement_noise"}
    assert series_equal(a, b)
    assert a.metrics == b.metrics or all(
        (a.metrics[k] == b.metrics[k]) or (math.isnan(a.metrics[k]) and math.isnan(b.metrics[k]))
        for k in a.metrics)


def test_seeds_differ_and_noiseless_runs_do_not_depend_on_seed():
    s1 = run([NOISY, "sim.duration=5", "seed=1"])
    s2 = run([NOISY, "sim.duration=5", "seed=2"])
    assert not np.array_equal(col(s1, "x"), col(s2, "x"))
    assert not np.array_equal(col(s1, "d_1"), col(s2, "d_1"))
    assert np.array_equal(col(s1, "x_ref"), col(s2, "x_ref"))  # the reference is not random
    q1 = run(["sim.duration=5", "seed=1"])
    q2 = run(["sim.duration=5", "seed=2"])
    assert series_equal(q1, q2)


# ------------------------------------------------------------------ divergence
def test_plain_adaptation_diverges_over_60s_without_raising():
    r = run(["sim.duration=60"])
    assert r.status == "diverged"
    t_div = r.metrics["t_diverge"]
    assert math.isfinite(t_div) and 0.0 < t_div < 60.0
    assert all(math.isnan(r.metrics[k]) for k in METRIC_NAMES if k != "t_diverge")
    # the series stops at the sample that diverged
    assert col(r, "t")[-1] == pytest.approx(t_div)
    assert len(r.timeseries) < 60000


def test_rows_the_kinematic_engine_does_not_write_never_make_a_run_diverge(monkeypatch):
    """The ideal inner loop writes no torque: whatever its uninitialised rows hold (here inf), the
    float32 overflow check reads only the rows the engine wrote, and the run stays ok."""
    import wmr_exp.core.simulate as simulate_module

    class Numpy:
        def __getattr__(self, name):
            return getattr(np, name)

        @staticmethod
        def empty(shape, *args, **kwargs):
            return np.full(shape, np.inf)

    monkeypatch.setattr(simulate_module, "np", Numpy())
    r = run(["controller/inner=ideal", "sim.duration=1"])
    assert r.status == "ok" and len(r.timeseries) == 1000
    assert np.isnan(col(r, "tau_1")).all() and np.isfinite(col(r, "x")).all()


def test_deadzone_adaptation_stays_ok_over_60s():
    r = run(["controller=paper_deadzone", "sim.duration=60"])
    assert r.status == "ok"
    assert len(r.timeseries) == 60000
    assert r.metrics["ss_err_pos"] < 1e-3


# ------------------------------------------------------------------ plant-side disturbances
def test_param_mismatch_changes_the_plant():
    nom = run(["sim.duration=5"])
    mis = run(["sim.duration=5", "disturbance=param_mismatch"])
    drawn = {k.removeprefix("param_mismatch_"): v for k, v in mis.sim.drawn.items()}
    assert set(drawn) == {"m_scale", "I_scale", "r_scale"}
    for key, bound in (("m_scale", 0.2), ("I_scale", 0.2), ("r_scale", 0.05)):
        assert 1.0 - bound <= drawn[key] <= 1.0 + bound
    assert any(drawn[k] != 1.0 for k in drawn)
    assert np.abs(col(mis, "x") - col(nom, "x")).max() > 1e-4
    assert np.array_equal(col(mis, "tau_1")[:1], col(nom, "tau_1")[:1])  # same start, then it differs
    other = run(["sim.duration=5", "disturbance=param_mismatch", "seed=3"])
    assert other.sim.drawn != drawn  # drawn per seed


def test_payload_acts_only_from_t0():
    t0 = 2.0
    nom = run(["sim.duration=4"])
    pay = run(["sim.duration=4", "disturbance=payload", f"disturbance.payload.t0={t0}"])
    t = col(nom, "t")
    before = t < t0 - 1e-9
    for k in nom.timeseries:
        assert np.array_equal(col(pay, k)[before], col(nom, k)[before], equal_nan=True), k
    after = ~before
    assert np.abs(col(pay, "x")[after] - col(nom, "x")[after]).max() > 1e-6
    assert np.abs(col(pay, "v")[after] - col(nom, "v")[after]).max() > 1e-6


def test_torque_saturation():
    r = run(["sim.duration=5", "disturbance=saturation", "disturbance.saturation.tau_max=0.5"])
    tau = np.concatenate([col(r, "tau_1"), col(r, "tau_2")])
    tau = tau[np.isfinite(tau)]
    assert tau.size > 0
    assert np.abs(tau).max() <= 0.5
    assert np.abs(tau).max() == pytest.approx(0.5)  # the paper preset asks for ~14 N m at the start
