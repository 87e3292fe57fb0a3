"""Robot model: tracking error (6), reduced dynamics (10)-(12) and the nominal inverse G^-1.

All functions are scalar routines (:func:`wmr_exp.core.jit.scalar`): compiled into the
engines, plain Python when called from Python.
"""

import math
from dataclasses import dataclass
from math import cos, pi, sin

from .fields import num, vector
from .jit import scalar

TWO_PI = 2.0 * pi


@scalar
def wrap_angle(a):
    """Wrap an angle to (-pi, pi]."""
    a = (a + pi) % TWO_PI - pi
    if a == -pi:
        a = pi
    return a


@scalar
def tracking_error(x, y, theta, x_r, y_r, theta_r):
    """Posture tracking error (6) in the robot frame, with theta_e wrapped to (-pi, pi]."""
    c, s = cos(theta), sin(theta)
    dx, dy = x_r - x, y_r - y
    return c * dx + s * dy, -s * dx + c * dy, wrap_angle(theta_r - theta)


@scalar
def sign(z):
    """sign with sign(0) = 0 (SPEC §1)."""
    if z > 0.0:
        return 1.0
    if z < 0.0:
        return -1.0
    return 0.0


@scalar
def sig(z, e):
    """sig^e(z) = |z|^e sign(z) (18)."""
    return abs(z) ** e * sign(z)


@scalar
def g_inverse(a_v, a_w, m, inertia, b, r):
    """tau = G^-1 a with G = M_bar^-1 B_bar (16); a = (v', omega') wanted.

    B_bar = (1/r) [[1, 1], [b, -b]], M_bar = diag(m, I), so
    tau_1 = r (m a_v + I a_w / b) / 2 and tau_2 = r (m a_v - I a_w / b) / 2.
    """
    f = m * a_v
    t = inertia * a_w / b
    return 0.5 * r * (f + t), 0.5 * r * (f - t)


@scalar
def plant_rhs(theta, v, w, tau_1, tau_2, m, inertia, b, r, f_d, t_d):
    """Right-hand side of kinematics (4) and reduced dynamics (10)-(12).

    mu' = M_bar^-1 (B_bar tau - tau_d_bar) with the plant's ("true") parameters;
    tau_d_bar = (f_d, t_d) is the force along the heading and the torque about z.
    """
    force = (tau_1 + tau_2) / r
    torque = b * (tau_1 - tau_2) / r
    return v * cos(theta), v * sin(theta), w, (force - f_d) / m, (torque - t_d) / inertia


@scalar
def friction(v, w, c_v, c_c, c_w, c_cw):
    """Viscous plus Coulomb friction (F, T), added to tau_d_bar (SPEC §1)."""
    return c_v * v + c_c * sign(v), c_w * w + c_cw * sign(w)


@dataclass
class PlantConfig:
    """Nominal physical parameters (section 5; r from SPEC §1) and the initial state."""

    m: float = num(4.0, gt=0.0, unit="kg")
    I: float = num(2.5, gt=0.0, unit="kg m^2")
    b: float = num(0.25, gt=0.0, unit="m")
    r: float = num(0.05, gt=0.0, unit="m")
    q0: list = vector([1.0, 1.0, math.pi / 6], 3, unit="m, m, rad")
    mu0: list = vector([0.0, 0.0], 2, unit="m/s, rad/s")
