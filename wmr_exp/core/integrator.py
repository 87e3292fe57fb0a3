"""One classical RK4 step of the plant (4), (10)-(12) with the torque held (SPEC §3)."""

from .jit import scalar
from .model import friction, plant_rhs


@scalar
def rk4_step(dt, x, y, th, v, w, tau_1, tau_2, m0, m1, m2, i0, i1, i2, b, r,
             f0, t0, f1, t1, f2, t2, c_v, c_c, c_w, c_cw):
    """Advance (x, y, theta, v, omega) over [t, t + dt]; (m, I, F_d, T_d) at t, t + dt/2, t + dt.

    The friction (viscous and Coulomb) is evaluated at each stage's velocities.
    """
    fv, fw = friction(v, w, c_v, c_c, c_w, c_cw)
    a = plant_rhs(th, v, w, tau_1, tau_2, m0, i0, b, r, fv + f0, fw + t0)
    # the right-hand side does not depend on (x, y): stages carry theta, v, omega only
    th2, v2, w2 = th + 0.5 * dt * a[2], v + 0.5 * dt * a[3], w + 0.5 * dt * a[4]
    fv2, fw2 = friction(v2, w2, c_v, c_c, c_w, c_cw)
    b2 = plant_rhs(th2, v2, w2, tau_1, tau_2, m1, i1, b, r, fv2 + f1, fw2 + t1)
    th3, v3, w3 = th + 0.5 * dt * b2[2], v + 0.5 * dt * b2[3], w + 0.5 * dt * b2[4]
    fv3, fw3 = friction(v3, w3, c_v, c_c, c_w, c_cw)
    c = plant_rhs(th3, v3, w3, tau_1, tau_2, m1, i1, b, r, fv3 + f1, fw3 + t1)
    th4, v4, w4 = th + dt * c[2], v + dt * c[3], w + dt * c[4]
    fv4, fw4 = friction(v4, w4, c_v, c_c, c_w, c_cw)
    d = plant_rhs(th4, v4, w4, tau_1, tau_2, m2, i2, b, r, fv4 + f2, fw4 + t2)
    h = dt / 6.0
    return (x + h * (a[0] + 2.0 * b2[0] + 2.0 * c[0] + d[0]),
            y + h * (a[1] + 2.0 * b2[1] + 2.0 * c[1] + d[1]),
            th + h * (a[2] + 2.0 * b2[2] + 2.0 * c[2] + d[2]),
            v + h * (a[3] + 2.0 * b2[3] + 2.0 * c[3] + d[3]),
            w + h * (a[4] + 2.0 * b2[4] + 2.0 * c[4] + d[4]))
