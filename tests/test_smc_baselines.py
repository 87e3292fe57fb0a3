"""The sliding-mode baselines added as loops: super-twisting and boundary-layer classic SMC.

On the nominal plant (controller model = plant) the reduced dynamics have no velocity terms,
so over one period with the torque held mu_{k+1} = mu_k + dt a_k exactly (RK4 of a constant
right-hand side). Both loops use s = mu_e + lambda int mu_e dt (integral by forward Euler),
hence, per channel, exactly (to rounding)

    s_{k+1} = s_k + (mu_c,k+1 - mu_c,k) - dt mu_c'_k - dt w_k + dt delta_k,

with a = mu_c' + lambda mu_e + w and delta = M_bar^-1 tau_d_bar the disturbance acceleration.
The tests check that recursion on the recorded series, then the theory of each loop:

* super-twisting (Levant 1993; Moreno & Osorio 2012): w = k1 |s|^(1/2) sgn(s) - v,
  v' = -k2 sgn(s). Moreno's Lyapunov function V = zeta^T P zeta never rises outside the
  sampling band, s reaches the band before Moreno's time bound, the band shrinks like dt^2
  (second-order sliding; classic SMC's like dt), and under a constant disturbance the
  integrator v converges to -delta.
* boundary layer (Slotine & Li 1991): w = K sat(s / phi); under a bounded disturbance
  |delta_i| <= D_i < K, s enters the layer before (|s(0)| - phi) / (K - D_i) and stays within
  phi, at the amplitude phi D_i / K of the linear law inside the layer, without chattering.
"""

import numpy as np
import pytest

from wmr_exp.experiment.runner import run

DT = 1e-3
M, INERTIA = 4.0, 2.5  # plant.paper
CHANNELS = (("s_1", "v_c", "dv_c"), ("s_2", "omega_c", "domega_c"))
K1, K2, LAM = 3.0, 4.4, 5.0  # conf/controller/super_twisting.yaml: the dataclass defaults
K, PHI = 2.0, 0.05           # conf/controller/classic_smc_bl.yaml


def col(r, name):
    return r.timeseries[name].to_numpy()


def sta_integrator(s, k2, dt):
    """v_k of the super-twisting algorithm from v_0 = 0 and v' = -k2 sgn(s) (forward Euler)."""
    return np.concatenate([[0.0], -k2 * dt * np.cumsum(np.sign(s[:-1]))])


def moreno(k1, k2):
    """P and Q of Moreno & Osorio (2012), and gamma of their time bound T = 2 V(0)^(1/2) / gamma."""
    p = 0.5 * np.array([[4.0 * k2 + k1 ** 2, -k1], [-k1, 2.0]])
    q = 0.5 * k1 * np.array([[2.0 * k2 + k1 ** 2, -k1], [-k1, 1.0]])
    lp, lq = np.linalg.eigvalsh(p), np.linalg.eigvalsh(q)
    assert lp.min() > 0 and lq.min() > 0  # positive definite for any k1, k2 > 0
    return p, lq.min() * np.sqrt(lp.min()) / lp.max()


def check_recursion(r, w_of, delta=(0.0, 0.0), dt=DT):
    for (s_name, c_name, dc_name), d in zip(CHANNELS, delta):
        s, mc, dmc = col(r, s_name), col(r, c_name), col(r, dc_name)
        pred = s[:-1] + np.diff(mc) - dt * dmc[:-1] - dt * w_of(s)[:-1] + dt * d
        assert np.abs(pred - s[1:]).max() <= 1e-12 * max(1.0, np.abs(s).max()), s_name


# ------------------------------------------------------------------ super-twisting
def test_super_twisting_closed_loop_recursion():
    r = run(["controller=super_twisting", "sim.duration=5"])
    assert r.status == "ok"
    check_recursion(r, lambda s: K1 * np.sqrt(np.abs(s)) * np.sign(s) - sta_integrator(s, K2, DT))


def test_super_twisting_lyapunov_function_and_finite_time():
    r = run(["controller=super_twisting", "sim.duration=10"])
    assert r.status == "ok"
    p, gamma = moreno(K1, K2)
    t = col(r, "t")
    for s_name, _, _ in CHANNELS:
        s = col(r, s_name)
        zeta = np.stack([np.sqrt(np.abs(s)) * np.sign(s), sta_integrator(s, K2, DT)])
        v = np.einsum("ik,ij,jk->k", zeta, p, zeta)
        assert v[0] > 1.0  # a real transient: s(0) = mu_c(0) - mu(0) != 0
        # V' = -|x1|^(-1/2) zeta^T Q zeta <= 0: sampled, V never rises while it is above the
        # sampling band (it rises only below ~1e-3 at dt = 1 ms)
        above = v[:-1] >= 1e-2
        assert np.all(np.diff(v)[above] <= 1e-12 * v[:-1][above]), s_name
        # finite time: s is in the sampling band |s| <= 5 dt^2 from some t_r on, t_r <= T
        band = 5.0 * DT ** 2
        outside = np.nonzero(np.abs(s) > band)[0]
        t_r = t[outside[-1] + 1]
        assert t_r <= 2.0 * np.sqrt(v[0]) / gamma, s_name
        assert t_r < 3.0  # (the bound is loose: 78 s and 355 s here)


def sliding_band(controller, dt):
    r = run([f"controller={controller}", "sim.duration=10", f"sim.dt={dt}"])
    assert r.status == "ok"
    t = col(r, "t")
    return max(np.abs(col(r, s)[t >= 5.0]).max() for s, _, _ in CHANNELS)


def test_super_twisting_is_second_order_sliding_and_classic_smc_first_order():
    """Sampled at dt, super-twisting keeps |s| = O(dt^2) (Levant 1993); a first-order sliding
    mode K sgn(s) only O(dt): halving dt divides the band by ~4 and by ~2."""
    sta = [sliding_band("super_twisting", dt) for dt in (2e-3, 1e-3, 5e-4)]
    smc = [sliding_band("classic_smc", dt) for dt in (2e-3, 1e-3, 5e-4)]
    for coarse, fine in zip(sta, sta[1:]):
        assert 3.5 < coarse / fine < 4.5
    assert sta[1] < 5.0 * 1e-3 ** 2
    for coarse, fine in zip(smc, smc[1:]):
        assert 1.0 < coarse / fine < 3.0
    assert smc[1] > 100.0 * sta[1]


def test_super_twisting_integrator_estimates_a_constant_disturbance():
    """disturbance=constant: F = 1 N, T = 0.5 N m, so delta = (F / m, T / I) and, at the
    second-order sliding mode x2 = v + delta = 0, v = -delta."""
    r = run(["controller=super_twisting", "disturbance=constant", "sim.duration=10"])
    assert r.status == "ok"
    delta = (1.0 / M, 0.5 / INERTIA)
    check_recursion(r, lambda s: K1 * np.sqrt(np.abs(s)) * np.sign(s) - sta_integrator(s, K2, DT), delta)
    t = col(r, "t")
    late = t >= 8.0
    for (s_name, _, _), d in zip(CHANNELS, delta):
        s = col(r, s_name)
        v = sta_integrator(s, K2, DT)
        assert abs(v[late].mean() + d) < 2e-3 * d + K2 * DT, s_name
        assert np.abs(s[late]).max() < 5.0 * DT ** 2


def test_super_twisting_torque_does_not_chatter_like_the_sign_law():
    sta = run(["controller=super_twisting"]).metrics["chattering_tv"]
    smc = run(["controller=classic_smc"]).metrics["chattering_tv"]
    assert sta < 1e-2 * smc


# ------------------------------------------------------------------ boundary layer
def sat(z):
    return np.clip(z, -1.0, 1.0)


def test_boundary_layer_recursion_and_no_chattering():
    bl = run(["controller=classic_smc_bl", "sim.duration=5"])
    assert bl.config_dict["controller"]["inner"]["phi"] == PHI
    check_recursion(bl, lambda s: K * sat(s / PHI))
    sign = run(["controller=classic_smc", "sim.duration=5"])
    check_recursion(sign, lambda s: K * np.sign(s))
    assert bl.metrics["chattering_tv"] < 1e-3 * sign.metrics["chattering_tv"]


@pytest.mark.parametrize("amplitude", [1.0, 3.0])
def test_boundary_layer_s_ultimately_within_phi_under_a_bounded_disturbance(amplitude):
    """disturbance=sinusoidal: tau_d_bar = (A sin t, A cos t), |delta_i| <= D_i = (A / m, A / I)
    < K. Outside the layer d|s_i|/dt <= -(K - D_i); inside, s_i' = -(K / phi) s_i + delta_i, whose
    response to the slow (1 rad/s) delta_i has the amplitude phi D_i / K (within 0.02 %)."""
    r = run(["controller=classic_smc_bl", "disturbance=sinusoidal", f"disturbance.sinusoidal.A={amplitude}"])
    assert r.status == "ok"
    t = col(r, "t")
    for (s_name, _, _), d_i in zip(CHANNELS, (amplitude / M, amplitude / INERTIA)):
        assert d_i < K
        s = col(r, s_name)
        outside = np.nonzero(np.abs(s) > PHI)[0]
        t_in = t[outside[-1] + 1] if outside.size else 0.0
        assert t_in <= (abs(s[0]) - PHI) / (K - d_i) + DT, s_name
        late = np.abs(s[t >= 5.0]).max()
        assert late <= PHI
        assert 0.99 * PHI * d_i / K <= late <= 1.001 * PHI * d_i / K, (s_name, late)
