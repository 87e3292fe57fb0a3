"""The torque engine (SPEC §3): zero-order-hold control at dt, RK4 plant. A template.

This file is not imported: :mod:`wmr_exp.core.engine_build` generates one engine per
(outer loop, inner loop) from its text, binding the line marked ``@bind`` to the two loops'
step functions and tuple types, expanding the line marked ``@record`` into one store per
column the inner loop fills and per signal either loop declares (rows after the columns),
and taking the outer loop's signals (``o_rec``) from the call marked ``@outer`` when it
declares some (:mod:`wmr_exp.core.controllers.loop`). The engine is generic
over the loops: it knows no loop by name, and reaches parameters, state and columns only
by name (named tuples and the row constants of :mod:`wmr_exp.core.columns`, which Numba
folds into the compiled code).

`simulate_kernel` is one compiled loop over control periods. At each sample t_k the
controller reads the (noisy) measurement; the outer loop gives mu_c and its exact
derivative (or a backward difference of mu_c, ``mu_c_dot_mode``), the inner loop the
torque. The torque is held over [t_k, t_k + dt] while the plant is advanced by one
classical RK4 step; the loops' states (surface integrals, adaptive estimates) advance once
per period. Everything time-dependent that does not depend on the state comes in as arrays:
the reference at the samples; the external disturbance and the plant's mass and inertia on
a half-step grid, so RK4 stages see exact values. The ideal inner loop (mu = mu_c) is the
kinematic engine, :mod:`wmr_exp.core.ideal_engine`.
"""

from math import isfinite

from wmr_exp.core.columns import (DOMEGA_C, DV_C, OMEGA, OMEGA_C, TAU_1, TAU_2, THETA, THETA_E, V,
                                  V_C, X, X_E, Y, Y_E)
from wmr_exp.core.controllers.loop import MU_C_DOT_BACKWARD, InnerIn, OuterIn
from wmr_exp.core.integrator import rk4_step
from wmr_exp.core.jit import engine
from wmr_exp.core.model import tracking_error

outer_step = inner_step = OuterP = OuterZ = InnerP = InnerZ = None  # @bind


@engine
def simulate_kernel(n, dt, ref, d_ext, m_true, i_true, b_true, r_true,
                    fric, tau_max, noise, use_noise, nominal,
                    op, oz0, ip, iz0, mu_c_dot_mode, state0, limit, out):
    """Run n control periods; fill out[row, k] (rows: wmr_exp.core.columns) but for the rows
    that follow from the inputs (t, the reference, d_1, d_2) or that the inner loop does not
    fill (simulate.py fills them). Returns (n_done, status).

    ref: (n + 1, 8) reference at the control samples;
    d_ext, m_true, i_true: on the half-step grid (2 n + 1 samples);
    noise: (n, 5) measurement noise on (x, y, theta, v, omega) when use_noise.
    nominal: (m, I, b, r) of the controller's model. op, ip: the outer and inner loop's
    parameters, oz0, iz0 their states at t_0 (plain tuples, in field order).
    """
    p_o, p_i = OuterP(*op), InnerP(*ip)
    z_o, z_i = OuterZ(*oz0), InnerZ(*iz0)
    m_n, i_n, b_n, r_n = nominal[0], nominal[1], nominal[2], nominal[3]
    x, y, th, v, w = state0[0], state0[1], state0[2], state0[3], state0[4]
    c_v, c_c, c_w, c_cw = fric[0], fric[1], fric[2], fric[3]
    v_c_prev = w_c_prev = 0.0
    for k in range(n):
        xm, ym, thm, vm, wm = x, y, th, v, w
        if use_noise:
            xm += noise[k, 0]
            ym += noise[k, 1]
            thm += noise[k, 2]
            vm += noise[k, 3]
            wm += noise[k, 4]
        x_e, y_e, th_e = tracking_error(xm, ym, thm, ref[k, 0], ref[k, 1], ref[k, 2])
        u_o = OuterIn(xm, ym, thm, vm, wm, x_e, y_e, th_e, ref[k, 0], ref[k, 1], ref[k, 2],
                      ref[k, 3], ref[k, 4], ref[k, 5], ref[k, 6], ref[k, 7], k, dt)
        v_c, w_c, dv_c, dw_c, z_o_next = outer_step(p_o, z_o, u_o)  # @outer
        if mu_c_dot_mode == MU_C_DOT_BACKWARD:
            if k == 0:
                dv_c, dw_c = 0.0, 0.0
            else:
                dv_c, dw_c = (v_c - v_c_prev) / dt, (w_c - w_c_prev) / dt
        v_c_prev, w_c_prev = v_c, w_c
        u_i = InnerIn(xm, ym, thm, vm, wm, x_e, y_e, th_e, v_c, w_c, dv_c, dw_c, v_c - vm, w_c - wm,
                      m_n, i_n, b_n, r_n, k, dt)
        tau1, tau2, z_i_next, rec = inner_step(p_i, z_i, u_i)
        if tau1 > tau_max:
            tau1 = tau_max
        elif tau1 < -tau_max:
            tau1 = -tau_max
        if tau2 > tau_max:
            tau2 = tau_max
        elif tau2 < -tau_max:
            tau2 = -tau_max
        j0 = 2 * k
        # record sample k: true posture and errors, velocities, controller internals
        ex, ey, eth = tracking_error(x, y, th, ref[k, 0], ref[k, 1], ref[k, 2])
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
        out[TAU_1, k] = tau1
        out[TAU_2, k] = tau2
        # @record
        # diverged: a non-finite state or torque, or an error or velocity beyond the limit
        # (a NaN or inf fails its comparison); & rather than `and` keeps the compiled code small
        ok = ((abs(ex) < limit) & (abs(ey) < limit) & (abs(v) < limit) & (abs(w) < limit)
              & isfinite(x) & isfinite(y) & isfinite(th) & isfinite(tau1) & isfinite(tau2))
        if not ok:
            return k, 1
        z_o, z_i = OuterZ(*z_o_next), InnerZ(*z_i_next)
        # RK4 over [t_k, t_k + dt] with the torque held
        x, y, th, v, w = rk4_step(dt, x, y, th, v, w, tau1, tau2,
                                  m_true[j0], m_true[j0 + 1], m_true[j0 + 2],
                                  i_true[j0], i_true[j0 + 1], i_true[j0 + 2], b_true, r_true,
                                  d_ext[j0, 0], d_ext[j0, 1], d_ext[j0 + 1, 0], d_ext[j0 + 1, 1],
                                  d_ext[j0 + 2, 0], d_ext[j0 + 2, 1], c_v, c_c, c_w, c_cw)
    return n, 0
