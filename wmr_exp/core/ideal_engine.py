"""The kinematic engine: the ideal inner loop mu = mu_c, so the robot obeys (4) under the
outer loop. A template, generated per outer loop like :mod:`wmr_exp.core.engine` (``@bind``,
``@outer`` and ``@record``: the outer loop's signals are those of the call at the sample
along the measured motion).

`simulate_ideal_kernel` advances the posture q by classical RK4 on q' = S(theta) mu_c(t, q)
with the outer loop evaluated at every stage (no zero-order hold: mu is mu_c exactly; the
loop's state is held over the period and advanced once per period). The reference comes
on a half-step grid (2 n + 1 samples). This is the setting of the outer-loop analysis
(26)-(30), where V2 (28) must not increase. Rows as in :mod:`wmr_exp.core.columns`;
simulate.py fills the torque loop's (NaN torque, no sliding variable or estimate).
"""

from math import cos, isfinite, sin

from wmr_exp.core.columns import DOMEGA_C, DV_C, OMEGA, OMEGA_C, THETA, THETA_E, V, V_C, X, X_E, Y, Y_E
from wmr_exp.core.controllers.loop import OuterIn
from wmr_exp.core.jit import engine, scalar
from wmr_exp.core.model import tracking_error

outer_step = OuterP = OuterZ = None  # @bind


@scalar
def _outer(p_o, z_o, ref, j, x, y, th, v, w, k, dt):
    """The outer loop at reference row j for the posture (x, y, theta) moving at (v, omega)."""
    x_e, y_e, th_e = tracking_error(x, y, th, ref[j, 0], ref[j, 1], ref[j, 2])
    u = OuterIn(x, y, th, v, w, x_e, y_e, th_e, ref[j, 0], ref[j, 1], ref[j, 2],
                ref[j, 3], ref[j, 4], ref[j, 5], ref[j, 6], ref[j, 7], k, dt)
    return outer_step(p_o, z_o, u)


@scalar
def _kinematics(p_o, z_o, ref, j, x, y, th, k, dt):
    """q' of (4) with mu = mu_c at reference row j (v, omega enter the loop only via mu_c')."""
    v_c, w_c, _, _, _ = _outer(p_o, z_o, ref, j, x, y, th, 0.0, 0.0, k, dt)  # @outer
    return v_c * cos(th), v_c * sin(th), w_c


@engine
def simulate_ideal_kernel(n, dt, ref, noise, use_noise, op, oz0, state0, limit, out):
    """Run n periods of (4) under the outer loop; fill out[row, k] for the posture, errors and
    velocity rows (simulate.py fills the others). Returns (n_done, status).

    ref: (2 n + 1, 8) reference on the grid t = j dt / 2;
    noise: (n, 5) measurement noise when use_noise (its v, omega columns are unused).
    """
    p_o, z_o = OuterP(*op), OuterZ(*oz0)
    x, y, th = state0[0], state0[1], state0[2]
    for k in range(n):
        j = 2 * k
        xm, ym, thm = x, y, th
        if use_noise:
            xm += noise[k, 0]
            ym += noise[k, 1]
            thm += noise[k, 2]
        v, w, _, _, _ = _outer(p_o, z_o, ref, j, xm, ym, thm, 0.0, 0.0, k, dt)  # @outer
        v_c, w_c, dv_c, dw_c, z_o_next = _outer(p_o, z_o, ref, j, xm, ym, thm, v, w, k, dt)  # @outer
        # written inline, as in the torque engine: a routine that takes the arrays would
        # add ~0.2 s to every cold compile
        ex, ey, eth = tracking_error(x, y, th, ref[j, 0], ref[j, 1], ref[j, 2])
        out[X, k] = x
        out[Y, k] = y
        out[THETA, k] = th
        out[X_E, k] = ex
        out[Y_E, k] = ey
        out[THETA_E, k] = eth
        out[V, k] = v
        out[OMEGA, k] = w
        out[V_C, k] = v_c
        out[OMEGA_C, k] = w_c
        out[DV_C, k] = dv_c
        out[DOMEGA_C, k] = dw_c
        # @record
        if not (isfinite(x) and isfinite(y) and isfinite(th) and isfinite(v) and isfinite(w)
                and abs(ex) < limit and abs(ey) < limit and abs(v) < limit and abs(w) < limit):
            return k, 1
        k1 = _kinematics(p_o, z_o, ref, j, x, y, th, k, dt)
        k2 = _kinematics(p_o, z_o, ref, j + 1, x + 0.5 * dt * k1[0], y + 0.5 * dt * k1[1],
                         th + 0.5 * dt * k1[2], k, dt)
        k3 = _kinematics(p_o, z_o, ref, j + 1, x + 0.5 * dt * k2[0], y + 0.5 * dt * k2[1],
                         th + 0.5 * dt * k2[2], k, dt)
        k4 = _kinematics(p_o, z_o, ref, j + 2, x + dt * k3[0], y + dt * k3[1], th + dt * k3[2], k, dt)
        x += dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        y += dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        th += dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
        z_o = OuterZ(*z_o_next)
    return n, 0
