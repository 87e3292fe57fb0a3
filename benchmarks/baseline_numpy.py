"""Straightforward per-step numpy baseline of the Ye & Wang (2020) paper preset.

This file is deliberately independent of the ``wmr_exp`` package: it is written
from SPEC.md sections 1-3 alone and serves two purposes:

* the speed baseline ("a straightforward per-step numpy implementation of the same
  equations"): small numpy arrays, ``np.linalg.solve`` per step, one Python loop
  over the control samples;
* an independent cross-check of the main engine's numbers for the paper preset
  (circle reference, nominal plant, optional constant disturbance).

Conventions (SPEC section 1-3):

* plant state ``(x, y, theta, v, omega)``; ``theta`` unwrapped, only ``theta_e``
  wrapped to (-pi, pi];
* ``mu' = M^-1 (B tau - tau_d)``, ``M = diag(m, I)``, ``B = (1/r)[[1, 1], [b, -b]]``;
* controller sampled at ``t_k = k dt``, torque held over the period (ZOH), plant
  advanced by one classical RK4 step per period; surface integrals and adaptive
  estimates advanced once per period by forward Euler;
* ``mu_c'`` either the exact time derivative of (15) along the measured motion
  (chain rule through the error dynamics (7)), or a backward difference over one
  control period (0 at k = 0).

Known limitation (SPEC section 2): (15) uses half angles of ``theta_e``, so it is
4 pi-periodic in ``theta_e``; with the wrapped ``theta_e`` the command ``mu_c`` jumps
when ``|theta_e|`` passes pi and the exact ``mu_c'`` does not see that jump. In the
paper preset ``theta_e`` starts at pi/6 and never gets near pi.

Run ``python benchmarks/baseline_numpy.py`` for a 20 s run, a self-check of the
``mu_c'`` derivation and the time per step.
"""

from __future__ import annotations

import time

import numpy as np

# ----------------------------------------------------------------------------
# Paper preset (SPEC section 1)
# ----------------------------------------------------------------------------
M_MASS = 4.0        # m   [kg]
I_INERTIA = 2.5     # I   [kg m^2]
B_HALF = 0.25       # b   [m]
R_WHEEL = 0.05      # r   [m] (not given by the paper; SPEC default)

Q0 = (1.0, 1.0, np.pi / 6.0)          # robot initial posture
MU0 = (0.0, 0.0)                      # robot initial velocities
QR0 = (1.0, 2.0, np.pi / 3.0)         # reference initial posture
V_R = 2.0                             # reference linear velocity [m/s]
W_R = 1.0                             # reference angular velocity [rad/s]

K1 = 1.0
K2 = 1.0
BETA1, BETA2 = 5.0, 1.0
SIGMA1, SIGMA2 = 2.0, 1.0
EPS1, EPS2 = 4.0 / 3.0, 0.5
ETA1, ETA2 = 1.5, 1.1

M_MAT = np.diag([M_MASS, I_INERTIA])
B_MAT = (1.0 / R_WHEEL) * np.array([[1.0, 1.0], [B_HALF, -B_HALF]])
G_MAT = np.linalg.solve(M_MAT, B_MAT)       # G = M^-1 B (nominal = true here)


# ----------------------------------------------------------------------------
# Small helpers
# ----------------------------------------------------------------------------
def wrap_pi(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def sig(z: np.ndarray, e: float) -> np.ndarray:
    """sig^e(z) = |z|^e sign(z), elementwise, with sign(0) = 0."""
    return np.abs(z) ** e * np.sign(z)


def reference(t: float):
    """The paper's circle: returns (x_r, y_r, theta_r, v_r, omega_r)."""
    x0, y0, th0 = QR0
    th_r = th0 + W_R * t
    x_r = x0 + (V_R / W_R) * (np.sin(th_r) - np.sin(th0))
    y_r = y0 - (V_R / W_R) * (np.cos(th_r) - np.cos(th0))
    return x_r, y_r, th_r, V_R, W_R


def tracking_error(x, y, th, x_r, y_r, th_r):
    """Posture tracking error (6), theta_e wrapped to (-pi, pi]."""
    dx = x_r - x
    dy = y_r - y
    x_e = np.cos(th) * dx + np.sin(th) * dy
    y_e = -np.sin(th) * dx + np.cos(th) * dy
    th_e = wrap_pi(th_r - th)
    return x_e, y_e, th_e


def outer_loop(x_e, y_e, th_e, v_r, w_r, v_r_dot=0.0):
    """Kinematic controller (15), exactly as SPEC section 2 writes it."""
    a = v_r * y_e
    den = 1.0 + a * a
    delta = -np.arctan(a)
    thb = th_e - delta
    dd_dy = -v_r / den
    dd_dv = -y_e / den
    w_c = (2.0 * y_e * v_r * np.cos(delta + 0.5 * thb)
           - dd_dv * v_r_dot
           - dd_dy * v_r * np.sin(th_e)
           + K2 * np.sin(0.5 * thb)
           + w_r)
    v_c = v_r * np.cos(th_e) + dd_dy * np.sin(0.5 * thb) * w_c + K1 * x_e
    return v_c, w_c


def outer_loop_dot(x_e, y_e, th_e, v, w, v_r, w_r):
    """Exact time derivative of (15) along the measured motion.

    Chain rule through the error dynamics (7) with the measured (v, omega), for a
    reference with v_r' = v_r'' = omega_r' = 0 (the paper's circle), so the
    ``dd/dv_r * v_r'`` term of (15) and its derivative vanish.
    Returns (v_c', omega_c').
    """
    # error dynamics (7)
    x_e_dot = y_e * w + v_r * np.cos(th_e) - v
    y_e_dot = -x_e * w + v_r * np.sin(th_e)
    th_e_dot = w_r - w

    a = v_r * y_e
    den = 1.0 + a * a
    delta = -np.arctan(a)
    thb = th_e - delta
    dd_dy = -v_r / den
    # d/dt of delta = -arctan(v_r y_e) with v_r constant
    delta_dot = dd_dy * y_e_dot
    # d/dt of dd/dy_e = -v_r / (1 + v_r^2 y_e^2)
    dd_dy_dot = 2.0 * v_r ** 3 * y_e * y_e_dot / den ** 2
    thb_dot = th_e_dot - delta_dot
    phi = delta + 0.5 * thb
    phi_dot = delta_dot + 0.5 * thb_dot

    w_c = (2.0 * y_e * v_r * np.cos(phi)
           - dd_dy * v_r * np.sin(th_e)
           + K2 * np.sin(0.5 * thb)
           + w_r)
    w_c_dot = (2.0 * v_r * (y_e_dot * np.cos(phi) - y_e * np.sin(phi) * phi_dot)
               - v_r * (dd_dy_dot * np.sin(th_e) + dd_dy * np.cos(th_e) * th_e_dot)
               + 0.5 * K2 * np.cos(0.5 * thb) * thb_dot)
    v_c_dot = (-v_r * np.sin(th_e) * th_e_dot
               + dd_dy_dot * np.sin(0.5 * thb) * w_c
               + dd_dy * 0.5 * np.cos(0.5 * thb) * thb_dot * w_c
               + dd_dy * np.sin(0.5 * thb) * w_c_dot
               + K1 * x_e_dot)
    return v_c_dot, w_c_dot


def plant_rhs(state: np.ndarray, tau: np.ndarray, tau_d: np.ndarray) -> np.ndarray:
    """Kinematics (4) and reduced dynamics mu' = M^-1 (B tau - tau_d)."""
    _, _, th, v, w = state
    mu_dot = np.linalg.solve(M_MAT, B_MAT @ tau - tau_d)
    return np.array([v * np.cos(th), v * np.sin(th), w, mu_dot[0], mu_dot[1]])


def rk4_step(state, tau, tau_d, dt):
    """One classical RK4 step with tau (ZOH) and tau_d held over the period."""
    k1 = plant_rhs(state, tau, tau_d)
    k2 = plant_rhs(state + 0.5 * dt * k1, tau, tau_d)
    k3 = plant_rhs(state + 0.5 * dt * k2, tau, tau_d)
    k4 = plant_rhs(state + dt * k3, tau, tau_d)
    return state + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


# ----------------------------------------------------------------------------
# Simulation
# ----------------------------------------------------------------------------
KEYS = ("t", "x", "y", "theta", "x_ref", "y_ref", "theta_ref",
        "x_e", "y_e", "theta_e", "v", "omega", "v_c", "omega_c",
        "dv_c", "domega_c", "tau_1", "tau_2", "s_1", "s_2",
        "xi_0", "xi_1", "xi_2")


def simulate_baseline(duration: float = 20.0, dt: float = 1e-3,
                      mu_c_dot: str = "exact", tau_d=(0.0, 0.0),
                      _timing: dict | None = None) -> dict:
    """Run the paper preset; return arrays at every control sample k = 0..N-1.

    mu_c_dot: "exact" (chain rule through (7)) or "backward"
              ((mu_c[k] - mu_c[k-1]) / dt, 0 at k = 0).
    tau_d:    constant disturbance (F_d [N], T_d [N m]) in the plant.
    """
    if mu_c_dot not in ("exact", "backward"):
        raise ValueError(f"mu_c_dot must be 'exact' or 'backward', got {mu_c_dot!r}")
    n = int(round(duration / dt))
    tau_d = np.asarray(tau_d, dtype=float)
    out = {key: np.zeros(n) for key in KEYS}

    state = np.array([Q0[0], Q0[1], Q0[2], MU0[0], MU0[1]], dtype=float)
    int1 = np.zeros(2)               # int sig^eps1(mu_e) dt
    int2 = np.zeros(2)               # int sig^eps2(mu_e) dt
    xi = np.zeros(3)                 # adaptive estimates xi_hat(0) = 0
    mu_e0 = None
    mu_c_prev = None

    t_start = time.perf_counter()
    for k in range(n):
        t = k * dt
        x, y, th, v, w = state
        mu = np.array([v, w])

        # reference, errors, outer loop
        x_r, y_r, th_r, v_r, w_r = reference(t)
        x_e, y_e, th_e = tracking_error(x, y, th, x_r, y_r, th_r)
        mu_c = np.array(outer_loop(x_e, y_e, th_e, v_r, w_r))

        if mu_c_dot == "exact":
            dmu_c = np.array(outer_loop_dot(x_e, y_e, th_e, v, w, v_r, w_r))
        else:
            dmu_c = np.zeros(2) if mu_c_prev is None else (mu_c - mu_c_prev) / dt
        mu_c_prev = mu_c

        # inner loop (17)-(23)
        mu_e = mu_c - mu
        if mu_e0 is None:
            mu_e0 = mu_e.copy()
        s = mu_e - mu_e0 + BETA1 * int1 + BETA2 * int2
        s_norm = np.linalg.norm(s)
        sgn_s = np.sign(s)
        q_norm = np.sqrt(x * x + y * y + th * th)
        qdot_sq = v * v + w * w
        d_hat = xi[0] + xi[1] * q_norm + xi[2] * qdot_sq
        rhs = (BETA1 * sig(mu_e, EPS1) + BETA2 * sig(mu_e, EPS2)
               + SIGMA1 * s_norm ** ETA1 * sgn_s
               + SIGMA2 * s_norm ** ETA2 * s
               + dmu_c + d_hat * sgn_s)
        tau = np.linalg.solve(G_MAT, rhs)

        # record sample k
        out["t"][k] = t
        out["x"][k], out["y"][k], out["theta"][k] = x, y, th
        out["x_ref"][k], out["y_ref"][k], out["theta_ref"][k] = x_r, y_r, th_r
        out["x_e"][k], out["y_e"][k], out["theta_e"][k] = x_e, y_e, th_e
        out["v"][k], out["omega"][k] = v, w
        out["v_c"][k], out["omega_c"][k] = mu_c
        out["dv_c"][k], out["domega_c"][k] = dmu_c
        out["tau_1"][k], out["tau_2"][k] = tau
        out["s_1"][k], out["s_2"][k] = s
        out["xi_0"][k], out["xi_1"][k], out["xi_2"][k] = xi

        # controller states: forward Euler, once per period
        int1 = int1 + dt * sig(mu_e, EPS1)
        int2 = int2 + dt * sig(mu_e, EPS2)
        xi = xi + dt * np.array([s_norm, s_norm * q_norm, s_norm * qdot_sq])

        # plant: one RK4 step with tau held (ZOH)
        state = rk4_step(state, tau, tau_d, dt)
    elapsed = time.perf_counter() - t_start
    if _timing is not None:
        _timing["seconds"] = elapsed
        _timing["steps"] = n
    return out


# ----------------------------------------------------------------------------
# Self-check of the mu_c' derivation
# ----------------------------------------------------------------------------
def check_mu_c_dot(res: dict | None = None, dt: float = 1e-3, verbose: bool = True) -> dict:
    """Verify the hand-derived exact mu_c' numerically, two ways.

    1. Along the simulated run: central difference of the recorded mu_c,
       (mu_c[k+1] - mu_c[k-1]) / (2 dt), against the recorded exact mu_c'.
       (O(dt) differences are expected where the ZOH torque jumps, since mu_c''
       is discontinuous at the samples; the check uses a relative tolerance.)
    2. Pointwise, at states from the run: the directional derivative of
       mu_c(q, t) along (q', 1) = (J(theta) mu, 1) by a central difference with
       h = 1e-6, against outer_loop_dot(...).  This isolates the formula.
    """
    if res is None:
        res = simulate_baseline(duration=5.0, dt=dt, mu_c_dot="exact")
    mu_c = np.stack([res["v_c"], res["omega_c"]], axis=1)
    dmu = np.stack([res["dv_c"], res["domega_c"]], axis=1)
    dt_run = res["t"][1] - res["t"][0]
    fd = (mu_c[2:] - mu_c[:-2]) / (2.0 * dt_run)
    err_run = np.max(np.abs(fd - dmu[1:-1]))
    scale_run = np.max(np.abs(dmu[1:-1]))

    h = 1e-6
    err_pt = 0.0
    scale_pt = 0.0
    idx = np.linspace(0, len(res["t"]) - 1, 40).astype(int)
    for k in idx:
        t = res["t"][k]
        x, y, th = res["x"][k], res["y"][k], res["theta"][k]
        v, w = res["v"][k], res["omega"][k]
        qdot = np.array([v * np.cos(th), v * np.sin(th), w])

        def mu_c_at(tt, q):
            x_r, y_r, th_r, v_r, w_r = reference(tt)
            x_e, y_e, th_e = tracking_error(q[0], q[1], q[2], x_r, y_r, th_r)
            return np.array(outer_loop(x_e, y_e, th_e, v_r, w_r))

        q = np.array([x, y, th])
        fd_pt = (mu_c_at(t + h, q + h * qdot) - mu_c_at(t - h, q - h * qdot)) / (2.0 * h)
        x_r, y_r, th_r, v_r, w_r = reference(t)
        x_e, y_e, th_e = tracking_error(x, y, th, x_r, y_r, th_r)
        exact = np.array(outer_loop_dot(x_e, y_e, th_e, v, w, v_r, w_r))
        err_pt = max(err_pt, np.max(np.abs(fd_pt - exact)))
        scale_pt = max(scale_pt, np.max(np.abs(exact)))

    ok = (err_run <= 1e-2 * max(scale_run, 1.0)) and (err_pt <= 1e-6 * max(scale_pt, 1.0))
    if verbose:
        print(f"mu_c' self-check: along-run max|central FD - exact| = {err_run:.3e} "
              f"(max|mu_c'| = {scale_run:.3e}); pointwise max err = {err_pt:.3e} "
              f"(scale {scale_pt:.3e}) -> {'OK' if ok else 'FAILED'}")
    return {"err_run": err_run, "scale_run": scale_run,
            "err_point": err_pt, "scale_point": scale_pt, "ok": ok}


def reach_time(res: dict, tol: float = 0.01) -> float:
    """First t from which ||s|| <= tol holds to the end (inf if never)."""
    s_norm = np.hypot(res["s_1"], res["s_2"])
    bad = np.nonzero(s_norm > tol)[0]
    if len(bad) == 0:
        return float(res["t"][0])
    if bad[-1] == len(s_norm) - 1:
        return float("inf")
    return float(res["t"][bad[-1] + 1])


def _main() -> None:
    timing: dict = {}
    duration, dt = 20.0, 1e-3
    res = simulate_baseline(duration=duration, dt=dt, mu_c_dot="exact", _timing=timing)
    check_mu_c_dot(res)
    n = timing["steps"]
    print(f"steps: {n}, loop time {timing['seconds']:.3f} s, "
          f"{1e6 * timing['seconds'] / n:.2f} us/step")
    print(f"final errors (t={res['t'][-1]:.3f}): x_e={res['x_e'][-1]:.6e} "
          f"y_e={res['y_e'][-1]:.6e} theta_e={res['theta_e'][-1]:.6e}")
    for ts in (1.0, 5.0, 10.0, 20.0):
        k = min(int(round(ts / dt)), n - 1)
        print(f"t={res['t'][k]:7.3f}: x={res['x'][k]:.6f} y={res['y'][k]:.6f} "
              f"theta={res['theta'][k]:.6f}")
    s_norm = np.hypot(res["s_1"], res["s_2"])
    print(f"reach_time(||s||<=0.01) = {reach_time(res):.3f} s, "
          f"final ||s|| = {s_norm[-1]:.3e}, max ||s|| = {s_norm.max():.3e}")
    print(f"final xi = ({res['xi_0'][-1]:.6f}, {res['xi_1'][-1]:.6f}, {res['xi_2'][-1]:.6f})")


if __name__ == "__main__":
    _main()
