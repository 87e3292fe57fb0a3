"""The kinematic engine: the ideal inner loop mu = mu_c, so the robot obeys (4) with (15).

`simulate_ideal_kernel` advances the posture q by classical RK4 on q' = S(theta) mu_c(t, q)
with the controller evaluated at every stage (no zero-order hold: mu is mu_c exactly).
The reference comes on a half-step grid (2 n + 1 samples). This is the setting of the
outer-loop analysis (26)-(30), where V2 (28) must not increase. Columns as in
:data:`wmr_exp.core.engine.COLUMNS`; torque-loop quantities are NaN, xi_hat stays at its
initial value.
"""

from math import cos, isfinite, sin

from .controllers.outer import outer_loop
from .jit import engine, scalar
from .model import tracking_error


@scalar
def _kinematics(outer_kind, op, ref, j, x, y, th):
    """q' of (4) with mu = mu_c at reference row j (v, omega enter (15) only via mu_c')."""
    x_e, y_e, th_e = tracking_error(x, y, th, ref[j, 0], ref[j, 1], ref[j, 2])
    v_c, w_c, _, _ = outer_loop(outer_kind, op, x_e, y_e, th_e, 0.0, 0.0, ref, j)
    return v_c * cos(th), v_c * sin(th), w_c


@engine
def simulate_ideal_kernel(n, dt, ref, noise, use_noise, outer_kind, op, state0, limit, out):
    """Run n periods of (4) under (15); fill out[col, k] for the posture, errors and velocity
    columns (simulate.py fills the others). Returns (n_done, status).

    ref: (2 n + 1, 8) reference on the grid t = j dt / 2;
    noise: (n, 5) measurement noise when use_noise (its v, omega columns are unused).
    """
    x, y, th = state0[0], state0[1], state0[2]
    for k in range(n):
        j = 2 * k
        xm, ym, thm = x, y, th
        if use_noise:
            xm += noise[k, 0]
            ym += noise[k, 1]
            thm += noise[k, 2]
        x_e, y_e, th_e = tracking_error(xm, ym, thm, ref[j, 0], ref[j, 1], ref[j, 2])
        v, w, _, _ = outer_loop(outer_kind, op, x_e, y_e, th_e, 0.0, 0.0, ref, j)
        v_c, w_c, dv_c, dw_c = outer_loop(outer_kind, op, x_e, y_e, th_e, v, w, ref, j)
        # as in engine.simulate_kernel, written inline there and here: a routine that takes
        # the arrays would add ~0.2 s to every cold compile
        ex, ey, eth = tracking_error(x, y, th, ref[j, 0], ref[j, 1], ref[j, 2])
        out[1, k] = x
        out[2, k] = y
        out[3, k] = th
        out[7, k] = ex
        out[8, k] = ey
        out[9, k] = eth
        out[10, k] = v
        out[11, k] = w
        out[12, k] = v_c
        out[13, k] = w_c
        out[14, k] = dv_c
        out[15, k] = dw_c
        if not (isfinite(x) and isfinite(y) and isfinite(th) and isfinite(v) and isfinite(w)
                and abs(ex) < limit and abs(ey) < limit and abs(v) < limit and abs(w) < limit):
            return k, 1
        k1 = _kinematics(outer_kind, op, ref, j, x, y, th)
        k2 = _kinematics(outer_kind, op, ref, j + 1, x + 0.5 * dt * k1[0], y + 0.5 * dt * k1[1],
                         th + 0.5 * dt * k1[2])
        k3 = _kinematics(outer_kind, op, ref, j + 1, x + 0.5 * dt * k2[0], y + 0.5 * dt * k2[1],
                         th + 0.5 * dt * k2[2])
        k4 = _kinematics(outer_kind, op, ref, j + 2, x + dt * k3[0], y + dt * k3[1], th + dt * k3[2])
        x += dt / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
        y += dt / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
        th += dt / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
    return n, 0
