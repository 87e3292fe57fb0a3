"""The simulation engine (SPEC §3): zero-order-hold control at dt, RK4 plant.

`simulate_kernel` is one compiled loop over control periods. At each sample t_k the
controller reads the (noisy) measurement, computes mu_c (outer loop), mu_c' and the
torque (inner loop); the torque is held over [t_k, t_k + dt] while the plant is
advanced by one classical RK4 step; the surface integrals and adaptive estimates are
advanced once per period by forward Euler. Everything time-dependent that does not
depend on the state comes in as arrays: the reference at the samples; the external
disturbance and the plant's mass and inertia on a half-step grid, so RK4 stages see exact
values. The ideal inner loop (mu = mu_c) is the kinematic engine,
:mod:`wmr_exp.core.ideal_engine`.
"""

from math import isfinite, sqrt

import numpy as np

from .controllers.asmc import adaptation_rate, asmc_accel
from .controllers.classic_smc import smc_accel
from .controllers.kanayama import kanayama_outer
from .controllers.outer import OUTER_PAPER
from .controllers.paper_kinematic import paper_outer
from .controllers.velocity_loop import velocity_accel
from .jit import engine
from .integrator import rk4_step
from .model import g_inverse, sig, tracking_error

COLUMNS = ("t", "x", "y", "theta", "x_ref", "y_ref", "theta_ref", "x_e", "y_e", "theta_e",
           "v", "omega", "v_c", "omega_c", "dv_c", "domega_c", "tau_1", "tau_2",
           "s_1", "s_2", "xi_0", "xi_1", "xi_2", "d_hat", "d_1", "d_2")
MU_C_DOT_EXACT, MU_C_DOT_BACKWARD = 0, 1


@engine
def simulate_kernel(n, dt, ref, d_ext, m_true, i_true, b_true, r_true,
                    fric, tau_max, noise, use_noise, nominal,
                    outer_kind, op, inner_kind, ip, mu_c_dot_mode,
                    state0, xi_init, limit, out):
    """Run n control periods; fill out[col, k] (see COLUMNS) but for the columns that follow
    from the inputs (t, the reference, d_1, d_2: simulate.fill_input_columns). Returns
    (n_done, status).

    ref: (n + 1, 8) reference at the control samples;
    d_ext, m_true, i_true: on the half-step grid (2 n + 1 samples);
    noise: (n, 5) measurement noise on (x, y, theta, v, omega) when use_noise.
    nominal: (m, I, b, r) of the controller's model. op / ip: loop parameters.
    """
    m_n, i_n, b_n, r_n = nominal[0], nominal[1], nominal[2], nominal[3]
    x, y, th, v, w = state0[0], state0[1], state0[2], state0[3], state0[4]
    xi0, xi1, xi2 = xi_init[0], xi_init[1], xi_init[2]
    c_v, c_c, c_w, c_cw = fric[0], fric[1], fric[2], fric[3]
    i11 = i12 = i21 = i22 = 0.0  # surface integrals
    ve0 = we0 = 0.0
    v_c_prev = w_c_prev = 0.0
    nan = np.nan
    for k in range(n):
        xm, ym, thm, vm, wm = x, y, th, v, w
        if use_noise:
            xm += noise[k, 0]
            ym += noise[k, 1]
            thm += noise[k, 2]
            vm += noise[k, 3]
            wm += noise[k, 4]
        x_e, y_e, th_e = tracking_error(xm, ym, thm, ref[k, 0], ref[k, 1], ref[k, 2])
        # controllers.outer.outer_loop written inline: as a routine taking the arrays it would
        # add ~0.1 s to every cold compile of this engine (the kinematic engine uses it)
        v_r, dv_r, ddv_r, w_r, dw_r = ref[k, 3], ref[k, 4], ref[k, 5], ref[k, 6], ref[k, 7]
        if outer_kind == OUTER_PAPER:
            v_c, w_c, dv_c, dw_c = paper_outer(x_e, y_e, th_e, vm, wm, v_r, dv_r, ddv_r, w_r, dw_r,
                                               op[0], op[1])
        else:
            v_c, w_c, dv_c, dw_c = kanayama_outer(x_e, y_e, th_e, vm, wm, v_r, dv_r, w_r, dw_r,
                                                  op[0], op[1], op[2])
        if mu_c_dot_mode == 1:
            if k == 0:
                dv_c, dw_c = 0.0, 0.0
            else:
                dv_c, dw_c = (v_c - v_c_prev) / dt, (w_c - w_c_prev) / dt
        v_c_prev, w_c_prev = v_c, w_c
        ve, we = v_c - vm, w_c - wm
        s1 = s2 = nan
        d_hat = nan
        tau1 = tau2 = nan
        qn = sqrt(xm * xm + ym * ym + thm * thm)
        dqn2 = vm * vm + wm * wm
        if inner_kind == 0:  # ASMC (18)-(23)
            if k == 0:
                ve0, we0 = ve, we
            beta1, beta2, eps1, eps2 = ip[0], ip[1], ip[4], ip[5]
            s1 = ve - ve0 + beta1 * i11 + beta2 * i21
            s2 = we - we0 + beta1 * i12 + beta2 * i22
            a_v, a_w, d_hat = asmc_accel(ve, we, s1, s2, dv_c, dw_c, xi0, xi1, xi2, qn, dqn2,
                                         beta1, beta2, ip[2], ip[3], eps1, eps2, ip[6], ip[7])
            tau1, tau2 = g_inverse(a_v, a_w, m_n, i_n, b_n, r_n)
            # forward Euler of the integrals in (18)
            i11 += dt * sig(ve, eps1)
            i12 += dt * sig(we, eps1)
            i21 += dt * sig(ve, eps2)
            i22 += dt * sig(we, eps2)
        elif inner_kind == 1:  # classic SMC
            s1 = ve + ip[0] * i11
            s2 = we + ip[0] * i12
            a_v, a_w = smc_accel(ve, we, s1, s2, dv_c, dw_c, ip[0], ip[1], ip[2])
            tau1, tau2 = g_inverse(a_v, a_w, m_n, i_n, b_n, r_n)
            i11 += dt * ve
            i12 += dt * we
        elif inner_kind == 2:  # plain velocity loop
            a_v, a_w = velocity_accel(ve, we, dv_c, dw_c, ip[0])
            tau1, tau2 = g_inverse(a_v, a_w, m_n, i_n, b_n, r_n)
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
        out[16, k] = tau1
        out[17, k] = tau2
        out[18, k] = s1
        out[19, k] = s2
        out[20, k] = xi0
        out[21, k] = xi1
        out[22, k] = xi2
        out[23, k] = d_hat
        # diverged: a non-finite state or torque, or an error or velocity beyond the limit
        # (a NaN or inf fails its comparison); & rather than `and` keeps the compiled code small
        ok = ((abs(ex) < limit) & (abs(ey) < limit) & (abs(v) < limit) & (abs(w) < limit)
              & isfinite(x) & isfinite(y) & isfinite(th) & isfinite(tau1) & isfinite(tau2))
        if not ok:
            return k, 1
        # adaptive estimates, forward Euler (22) / (31)-(33)
        if inner_kind == 0:
            r0, r1, r2 = adaptation_rate(s1, s2, qn, dqn2, ip[8], ip[9])
            xi0 += dt * r0
            xi1 += dt * r1
            xi2 += dt * r2
        # RK4 over [t_k, t_k + dt] with the torque held
        x, y, th, v, w = rk4_step(dt, x, y, th, v, w, tau1, tau2,
                                  m_true[j0], m_true[j0 + 1], m_true[j0 + 2],
                                  i_true[j0], i_true[j0 + 1], i_true[j0 + 2], b_true, r_true,
                                  d_ext[j0, 0], d_ext[j0, 1], d_ext[j0 + 1, 0], d_ext[j0 + 1, 1],
                                  d_ext[j0 + 2, 0], d_ext[j0 + 2, 1], c_v, c_c, c_w, c_cw)
    return n, 0
