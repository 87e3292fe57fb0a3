"""The repairs of the paper's adaptation (issue 24: asmc_sigma, asmc_emod, asmc_proj, asmc_qe,
asmc_bl) against hand computations on known signals, their recursions recomputed from whole
runs, and the bounds (Lyapunov-style) each one guarantees.

Step-level tests call a loop's step as plain Python (its compiled helpers run as Python too);
whole-run tests use :func:`wmr_exp.run` (1 s of the paper's setup, the compiled engine).
"""

import math

import numpy as np
import pytest

import wmr_exp
from wmr_exp.core.controllers.classic_smc import sat_or_sign
from wmr_exp.core.controllers.loop import InnerIn, param_values
from wmr_exp.core.controllers.registry import find
from wmr_exp.core.model import sig, sign

DT = 1e-3
M, I, B, R = 4.0, 2.5, 0.25, 0.05   # the paper's nominal model (SPEC §1)
# deterministic (noise-free, so the recorded posture is what the controller measured) and
# disturbed enough for ||s|| to move xi_hat
SINE = ["disturbance=sinusoidal", "disturbance.sinusoidal.A=4", "disturbance.sinusoidal.w=20"]


def loop(name, **params):
    """(loop, parameter tuple) of inner loop ``name`` with ``params`` set."""
    lp = find("inner", name)
    return lp, lp.param_tuple(*param_values(lp.params(**params)))


def signals(k=5, v_e=0.05, omega_e=-0.03, **kw):
    """One sample's InnerIn: a posture far from the origin, the paper's nominal model."""
    base = dict(x=3.0, y=-2.0, theta=7.0, v=1.8, omega=0.9, x_e=0.1, y_e=-0.2, theta_e=0.05,
                v_c=1.8 + v_e, omega_c=0.9 + omega_e, dv_c=0.3, domega_c=-0.2, v_e=v_e, omega_e=omega_e,
                m=M, I=I, b=B, r=R, k=k, dt=DT)
    base.update(kw)
    return InnerIn(**base)


def state_with_s(lp, p, s1, s2, xi, u):
    """A state at k >= 1 whose surface (18) is (s1, s2) at the signals ``u``: mu_e(0) = mu_e,
    the sig^eps1 integrals s_i / beta1, the others 0."""
    return lp.state_tuple(s1 / p.beta1, s2 / p.beta1, 0.0, 0.0, u.v_e, u.omega_e, *xi)


def hold_s(lp, p, z, u, n):
    """xi_hat over ``n`` steps at the constant surface and signals of (z, u): the integrals
    are held, only xi_hat is fed back (rows: k = 0..n)."""
    out = [z[-3:]]
    for _ in range(n):
        z = lp.state_tuple(*z[:6], *lp.step(p, z, u)[2][6:])
        out.append(z[-3:])
    return np.array(out)


def torque_by_hand(p, ve, we, s1, s2, w1, w2, dv_c, dw_c, d_hat):
    """(23) with switching direction w, tau = G^-1 a written out (SPEC §1-§2)."""
    ns = math.hypot(s1, s2)
    k_sgn, k_lin = p.sigma1 * ns ** p.eta1 + d_hat, p.sigma2 * ns ** p.eta2
    a_v = p.beta1 * sig(ve, p.eps1) + p.beta2 * sig(ve, p.eps2) + k_sgn * w1 + k_lin * s1 + dv_c
    a_w = p.beta1 * sig(we, p.eps1) + p.beta2 * sig(we, p.eps2) + k_sgn * w2 + k_lin * s2 + dw_c
    return R * (M * a_v + I * a_w / B) / 2, R * (M * a_v - I * a_w / B) / 2


# ------------------------------------------------------------------ the laws on known signals

def test_sigma_mod_decays_as_exp_minus_sigma_a_t_when_s_is_zero():
    """||s|| = 0 (mu_e = mu_e(0) = 0, no integral): xi_hat' = -sigma_a xi_hat, by forward Euler
    exactly (1 - sigma_a dt)^k, below exp(-sigma_a t) by the Euler error sigma_a^2 dt t / 2."""
    sigma_a, xi0, n = 2.0, np.array([0.7, 0.3, 0.05]), 2000
    lp, p = loop("asmc_sigma", sigma_a=sigma_a)
    u = signals(v_e=0.0, omega_e=0.0)
    z = lp.state_tuple(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *xi0)
    xi = [xi0]
    for _ in range(n):
        tau_1, tau_2, z_next, rec = lp.step(p, z, u)
        assert rec[:2] == (0.0, 0.0) and z_next[:4] == (0.0,) * 4  # s stays 0
        z = lp.state_tuple(*z_next)
        xi.append(z[-3:])
    xi, k = np.array(xi), np.arange(n + 1)[:, None]
    np.testing.assert_allclose(xi, xi0 * (1.0 - sigma_a * DT) ** k, rtol=1e-12)
    exact, t = xi0 * np.exp(-sigma_a * DT * k), DT * k
    assert np.all(xi[1:] < exact[1:])
    np.testing.assert_allclose(exact - xi, exact * sigma_a ** 2 * DT * t / 2, rtol=0.01, atol=1e-15)
    # the plain law (22) keeps xi_hat where it is when ||s|| = 0
    plain, pp = loop("asmc", xi_init=list(xi0))
    assert plain.step(pp, plain.state_tuple(*(0.0,) * 6, *xi0), u)[2][6:] == tuple(xi0)


def test_sigma_and_e_mod_move_to_their_fixed_points_at_constant_s():
    """At a constant s and phi = (1, ||q||, ||q'||^2): sigma-mod's xi_hat tends to ||s|| phi / sigma_a,
    by xi_k - xi* = (1 - sigma_a dt)^k (xi_0 - xi*); e-mod's to phi / sigma_e whatever ||s|| is,
    by (1 - dt ||s|| sigma_e)^k."""
    u = signals()
    phi = np.array([1.0, math.sqrt(u.x ** 2 + u.y ** 2 + u.theta ** 2), u.v ** 2 + u.omega ** 2])
    xi0, n = np.array([0.2, 0.0, 1.0]), 3000
    lp, p = loop("asmc_sigma", sigma_a=3.0)
    ns = math.hypot(0.03, -0.04)
    xi = hold_s(lp, p, state_with_s(lp, p, 0.03, -0.04, xi0, u), u, n)
    star = ns * phi / 3.0
    np.testing.assert_allclose(xi, star + (1 - 3.0 * DT) ** np.arange(n + 1)[:, None] * (xi0 - star), rtol=1e-9)
    lp, p = loop("asmc_emod", sigma_e=50.0)
    for s1, s2 in ((0.03, -0.04), (0.3, 0.4)):
        ns = math.hypot(s1, s2)
        xi = hold_s(lp, p, state_with_s(lp, p, s1, s2, xi0, u), u, n)
        ratio = (1 - DT * ns * 50.0) ** np.arange(n + 1)[:, None]
        np.testing.assert_allclose(xi, phi / 50.0 + ratio * (xi0 - phi / 50.0), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(xi[-1], phi / 50.0, rtol=1e-9)  # the fixed point, independent of ||s||


def test_projection_never_leaves_its_box_and_is_the_plain_law_inside():
    """Over random signals: asmc_proj's torque is asmc's (plain (22)) from the same state, and
    its xi_hat the plain Euler step, bit for bit where that step stays in [0, xi_max], else
    its clip; xi_hat never leaves the box."""
    rng = np.random.default_rng(24)
    xi_max = 0.05
    lp, p = loop("asmc_proj", xi_max=xi_max)
    plain, pp = loop("asmc")
    z, clipped = lp.state_tuple(*lp.initial_state(lp.params())), 0
    for k in range(3000):
        u = signals(k=k, v_e=rng.normal(0, 0.3), omega_e=rng.normal(0, 0.3), x=rng.normal(0, 30),
                    y=rng.normal(0, 30), theta=rng.normal(0, 30), v=rng.normal(0, 2), omega=rng.normal(0, 2))
        tau_1, tau_2, z_next, rec = lp.step(p, z, u)
        ref = plain.step(pp, plain.state_tuple(*z), u)
        assert (tau_1, tau_2, z_next[:6], rec) == (ref[0], ref[1], ref[2][:6], ref[3])
        for got, free in zip(z_next[6:], ref[2][6:]):
            assert 0.0 <= got <= xi_max
            assert got == (free if free <= xi_max else xi_max)
            clipped += free > xi_max
        z = lp.state_tuple(*z_next)
    assert clipped > 100  # the box was active


def test_sat_is_sgn_outside_the_layer_and_s_over_phi_b_inside_per_channel():
    """sat(s / phi_b) elementwise: the torque of asmc_bl is asmc's (23) with sgn(s) where both
    |s_i| > phi_b, and (23) with s_i / phi_b in each channel inside the layer (by hand)."""
    assert [sat_or_sign(z, 0.1) for z in (-0.3, -0.1, -0.05, 0.0, 0.02, 0.1, 2.0)] == pytest.approx(
        [-1.0, -1.0, -0.5, 0.0, 0.2, 1.0, 1.0], rel=1e-15)
    assert [sat_or_sign(z, 0.0) for z in (-0.3, 0.0, 1e-12)] == [-1.0, 0.0, 1.0]
    phi_b, xi = 0.1, (0.4, 0.02, 0.01)
    lp, p = loop("asmc_bl", phi_b=phi_b)
    plain, pp = loop("asmc")
    u = signals()
    d_hat = xi[0] + xi[1] * math.sqrt(u.x ** 2 + u.y ** 2 + u.theta ** 2) + xi[2] * (u.v ** 2 + u.omega ** 2)
    for s1, s2 in ((0.3, -0.25), (-0.5, 0.11), (0.04, -0.3), (0.04, -0.07), (0.0, 0.09)):
        z = state_with_s(lp, p, s1, s2, xi, u)
        tau_1, tau_2, _, rec = lp.step(p, z, u)
        assert rec[0] == pytest.approx(s1, abs=1e-15) and rec[1] == pytest.approx(s2, abs=1e-15)
        s1, s2 = rec[0], rec[1]
        w = [sign(s) if abs(s) > phi_b else s / phi_b for s in (s1, s2)]
        want = torque_by_hand(p, u.v_e, u.omega_e, s1, s2, *w, u.dv_c, u.domega_c, d_hat)
        assert (tau_1, tau_2) == pytest.approx(want, rel=1e-12)
        if min(abs(s1), abs(s2)) > phi_b:
            assert (tau_1, tau_2) == plain.step(pp, plain.state_tuple(*z), u)[:2]
        else:
            assert (tau_1, tau_2) != pytest.approx(torque_by_hand(p, u.v_e, u.omega_e, s1, s2, sign(s1), sign(s2),
                                                                  u.dv_c, u.domega_c, d_hat), rel=1e-6)


# ------------------------------------------------------------------ whole runs

def series(overrides):
    r = wmr_exp.run(["sim.duration=1", *overrides])
    assert r.status == "ok", (overrides, r.status)
    return r.sim.series, r.metrics, r.config["controller"]["inner"]


def test_neutral_settings_are_the_paper_bit_for_bit():
    """sigma_a = 0, sigma_e = 0, a box no estimate reaches and phi_b = 0 (sgn) are (22)/(23):
    the same run as paper to the bit, measurement noise included (the rest of (23) is kept)."""
    base, _, _ = series(["controller=paper", "disturbance=measurement_noise"])
    for preset, key, value in (("paper_sigma", "sigma_a", 0), ("paper_emod", "sigma_e", 0),
                               ("paper_proj", "xi_max", 1e300), ("paper_bl", "phi_b", 0)):
        got, _, _ = series([f"controller={preset}", f"controller.inner.{key}={value}", "disturbance=measurement_noise"])
        for name, col in base.items():
            assert np.array_equal(got[name], col, equal_nan=True), (preset, name)


RECURSIONS = {  # xi_hat(k+1) from xi_hat(k), ||s_k||, phi_k and the loop's parameters
    "paper_sigma": lambda xi, ns, phi, p: xi + DT * (ns * phi - p["sigma_a"] * xi),
    "paper_emod": lambda xi, ns, phi, p: xi + DT * ns * (phi - p["sigma_e"] * xi),
    "paper_proj": lambda xi, ns, phi, p: np.clip(xi + DT * ns * phi, 0.0, p["xi_max"]),
    "paper_qe": lambda xi, ns, phi, p: xi + DT * ns * phi,
    "paper_bl": lambda xi, ns, phi, p: xi + DT * ns * phi,
}


@pytest.mark.parametrize("preset", sorted(RECURSIONS))
def test_each_law_in_the_engine_is_its_recursion_on_the_recorded_signals(preset):
    """From a run's recorded series (noise-free: the recorded posture is the measured one):
    phi = (1, ||q||, ||q'||^2) (||q_e|| for paper_qe), d_hat = xi_hat . phi, xi_hat's Euler step
    of the loop's law, and the torque (23) (sat(s / phi_b) for paper_bl) written out by hand."""
    extra = ["controller.inner.xi_max=0.002"] if preset == "paper_proj" else []  # a box that binds
    s, _, p = series([f"controller={preset}", *SINE, *extra])
    if preset == "paper_qe":
        phi1 = np.sqrt(s["x_e"] ** 2 + s["y_e"] ** 2 + s["theta_e"] ** 2)
    else:
        phi1 = np.sqrt(s["x"] ** 2 + s["y"] ** 2 + s["theta"] ** 2)
    phi = np.stack([np.ones_like(phi1), phi1, s["v"] ** 2 + s["omega"] ** 2], axis=1)
    xi = np.stack([s["xi_0"], s["xi_1"], s["xi_2"]], axis=1)
    ns = np.hypot(s["s_1"], s["s_2"])[:, None]
    np.testing.assert_allclose(s["d_hat"], np.sum(xi * phi, axis=1), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(xi[1:], RECURSIONS[preset](xi[:-1], ns[:-1], phi[:-1], p), rtol=1e-9, atol=1e-15)
    assert xi[-1].min() > 0.0
    if preset == "paper_proj":
        assert xi.max() == 0.002
    gains = loop("asmc")[1]._replace(**{k: p[k] for k in ("beta1", "beta2", "sigma1", "sigma2", "eps1", "eps2",
                                                           "eta1", "eta2")})
    phi_b = p.get("phi_b", 0.0)
    for k in range(0, len(ns), 7):
        s1, s2 = s["s_1"][k], s["s_2"][k]
        want = torque_by_hand(gains, s["v_c"][k] - s["v"][k], s["omega_c"][k] - s["omega"][k], s1, s2,
                              sat_or_sign(s1, phi_b), sat_or_sign(s2, phi_b), s["dv_c"][k], s["domega_c"][k],
                              s["d_hat"][k])
        assert (s["tau_1"][k], s["tau_2"][k]) == pytest.approx(want, rel=1e-9, abs=1e-12), k


def test_sigma_mod_bounds_xi_hat_by_s_max_phi_max_over_sigma_a():
    """xi_hat_i' <= S Phi_i - sigma_a xi_hat_i with S = max ||s||, Phi_i = max phi_i, so from 0
    xi_hat_i <= S Phi_i / sigma_a (the Euler recursion too: sigma_a dt < 1); the bound is met
    to within a factor of 2 in one second."""
    s, _, p = series(["controller=paper_sigma", "controller.inner.sigma_a=20", *SINE])
    phi_max = np.array([1.0, np.max(np.sqrt(s["x"] ** 2 + s["y"] ** 2 + s["theta"] ** 2)),
                        np.max(s["v"] ** 2 + s["omega"] ** 2)])
    bound = np.max(np.hypot(s["s_1"], s["s_2"])) * phi_max / p["sigma_a"]
    reached = np.array([s[f"xi_{i}"].max() for i in range(3)]) / bound
    assert np.all(reached <= 1.0 + 1e-12) and np.all(reached > 0.5), reached


def test_e_mod_bounds_xi_hat_by_phi_max_over_sigma_e_whatever_s():
    """xi_hat_i' = ||s|| (phi_i - sigma_e xi_hat_i) <= ||s|| sigma_e (Phi_i / sigma_e - xi_hat_i): from 0,
    xi_hat_i <= Phi_i / sigma_e for any ||s|| (the Euler recursion while dt ||s|| sigma_e <= 1)."""
    s, _, p = series(["controller=paper_emod", *SINE])
    assert DT * np.max(np.hypot(s["s_1"], s["s_2"])) * p["sigma_e"] <= 1.0
    phi_max = np.array([1.0, np.max(np.sqrt(s["x"] ** 2 + s["y"] ** 2 + s["theta"] ** 2)),
                        np.max(s["v"] ** 2 + s["omega"] ** 2)])
    reached = np.array([s[f"xi_{i}"].max() for i in range(3)]) / (phi_max / p["sigma_e"])
    assert np.all(reached <= 1.0 + 1e-12) and np.all(reached > 0.5), reached


@pytest.mark.parametrize("name, monotone", [("asmc_bl", True), ("asmc", False)])
def test_boundary_layer_v_never_rises_on_the_nominal_plant(name, monotone):
    """The loop against the nominal plant sampled at dt (mu_(k+1) = mu_k + dt G tau_k, mu_c held,
    mu_c' = 0), from s = (0.6, -0.4): s_(k+1) = s_k - dt ((sigma1 ||s||^eta1 + d_hat) w(s_k) +
    sigma2 ||s||^eta2 s_k), so V = ||s||^2 / 2 of (26) never rises with w = sat(s / phi_b) and
    ||s|| falls geometrically inside the layer, which is invariant; with sgn(s) V chatters
    at a band of order dt d_hat once s reaches 0. d_hat = 0.5 (xi_hat frozen: the law alone)."""
    lp, p = loop(name, xi_init=[0.5, 0.0, 0.0], adaptation="frozen", **({"phi_b": 0.1} if name == "asmc_bl" else {}))
    v_c, w_c = 1.8, 0.9
    v, w = v_c - 0.6, w_c + 0.4
    z = lp.state_tuple(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0)  # mu_e(0) = 0: s = mu_e
    V, inside = [], []
    for k in range(1, 4000):
        u = signals(k=k, v=v, omega=w, v_c=v_c, omega_c=w_c, dv_c=0.0, domega_c=0.0, v_e=v_c - v, omega_e=w_c - w)
        tau_1, tau_2, z_next, rec = lp.step(p, z, u)
        V.append(0.5 * (rec[0] ** 2 + rec[1] ** 2))
        inside.append(max(abs(rec[0]), abs(rec[1])) <= 0.1)
        v += DT * (tau_1 + tau_2) / (R * M)        # mu' = G tau = M_bar^-1 B_bar tau, nominal
        w += DT * B * (tau_1 - tau_2) / (R * I)
        z = lp.state_tuple(*z_next)
    rises = np.diff(V) > 1e-18
    assert V[0] == pytest.approx(0.5 * (0.6 ** 2 + 0.4 ** 2))
    if monotone:
        assert not rises.any() and V[-1] < 1e-12
        first = inside.index(True)
        assert all(inside[first:])
    else:
        band = max(V[-1000:])  # |s_i| of order dt (sigma1 ||s||^eta1 + d_hat), d_hat = 0.5
        assert rises.sum() > 100 and (0.1 * DT * 0.5) ** 2 < band < (2 * DT * 1.0) ** 2, band


def test_qe_is_translation_invariant_and_paper_is_not():
    """The same run moved by the SPEC §5 frame offset (scenario.offset_x = 30 m), with the
    default measurement noise: paper_qe's errors, torques, surface, d_hat and metrics are the
    same to round-off; paper's d_hat sees ||q|| and its torques differ."""
    noisy = ["disturbance=measurement_noise"]
    for preset, invariant in (("paper_qe", True), ("paper", False)):
        a, ma, _ = series([f"controller={preset}", *noisy])
        b, mb, _ = series([f"controller={preset}", *noisy, "scenario.offset_x=30"])
        assert np.max(np.abs(b["x_ref"] - a["x_ref"] - 30.0)) < 1e-12  # the task moved
        diff = {k: np.max(np.abs(b[k] - a[k])) for k in ("x_e", "y_e", "theta_e", "s_1", "s_2", "tau_1", "tau_2",
                                                         "d_hat", "xi_0", "xi_1", "xi_2")}
        if invariant:
            assert max(diff.values()) < 1e-9, diff
            for k, v in ma.items():
                if isinstance(v, float) and math.isfinite(v):
                    assert mb[k] == pytest.approx(v, rel=1e-9, abs=1e-12), k
        else:
            assert diff["tau_1"] > 1.0 and diff["d_hat"] > 1.0, diff
