"""Super-twisting sliding mode (second-order SMC) on a linear surface: inner loop ``super_twisting``.

Per channel i (v and omega), on the surface of the classic SMC s = mu_e + lambda int mu_e dt,
the super-twisting algorithm (Levant 1993, "Sliding order and sliding accuracy in sliding
mode control", Int. J. Control 58(6); Moreno & Osorio 2012, "Strict Lyapunov functions for
the super-twisting algorithm", IEEE TAC 57(4)):

    w_i  = k1 |s_i|^(1/2) sgn(s_i) - v_i,      v_i' = -k2 sgn(s_i)
    tau  = G^-1 (mu_c' + lambda mu_e + w)

On the plant mu' = G tau - delta, with delta = M_bar^-1 tau_d_bar the disturbance
acceleration, s' = mu_e' + lambda mu_e = -w + delta, so each channel obeys

    x1' = -k1 |x1|^(1/2) sgn(x1) + x2,     x2' = -k2 sgn(x1) + delta_i',
    x1 = s_i, x2 = v_i + delta_i.

The control is continuous (the switching sgn(s) is integrated), so the torque does not
chatter like K sgn(s). With delta' = 0, Moreno & Osorio's V = zeta^T P zeta, zeta =
(|x1|^(1/2) sgn(x1), x2), P = [[4 k2 + k1^2, -k1], [-k1, 2]] / 2, satisfies
V' = -|x1|^(-1/2) zeta^T Q zeta with Q = (k1 / 2) [[2 k2 + k1^2, -k1], [-k1, 1]] > 0 for any
k1, k2 > 0, so s and v + delta reach 0 in finite time T <= 2 V(0)^(1/2) / gamma,
gamma = lambda_min(Q) lambda_min(P)^(1/2) / lambda_max(P); v then equals -delta (the
integrator estimates the disturbance). With |delta_i'| <= L, k1 = 1.5 L^(1/2), k2 = 1.1 L
is Levant's (2003) common choice; the defaults take L = 4 m/s^3, above the derivative of the
default band-limited random disturbance (~4 m/s^3 at 5 Hz). Sampled at dt, s stays in a
band of order dt^2 (Levant 2003).

Units: s_1 in m/s, s_2 in rad/s; k1 in (m/s)^(1/2)/s (rad for omega), k2 in m/s^3 (rad/s^3).
"""

from dataclasses import dataclass
from math import sqrt

from ..fields import num
from ..model import g_inverse, sign
from .loop import inner_loop


@dataclass
class SuperTwistingInner:
    """Super-twisting gains k1, k2 on the surface s = mu_e + lambda int mu_e dt (both channels)."""

    lam: float = num(5.0, gt=0.0, unit="1/s", search=(0.1, 50.0, "log"))
    k1: float = num(3.0, gt=0.0, unit="(m/s)^0.5/s", search=(0.05, 50.0, "log"))
    k2: float = num(4.4, gt=0.0, unit="m/s^3", search=(0.05, 200.0, "log"))


@inner_loop("super_twisting", SuperTwistingInner, state=("int_v", "int_omega", "v_1", "v_2"),
            columns=("s_1", "s_2"))
def step(p, z, u):
    """w = k1 |s|^(1/2) sgn(s) - v per channel, tau = G^-1 (mu_c' + lambda mu_e + w); the
    surface integral and v' = -k2 sgn(s) by forward Euler over dt (SPEC §3)."""
    ve, we, dt = u.v_e, u.omega_e, u.dt
    s1 = ve + p.lam * z.int_v
    s2 = we + p.lam * z.int_omega
    sg1, sg2 = sign(s1), sign(s2)
    w1 = p.k1 * sqrt(abs(s1)) * sg1 - z.v_1
    w2 = p.k1 * sqrt(abs(s2)) * sg2 - z.v_2
    tau_1, tau_2 = g_inverse(u.dv_c + p.lam * ve + w1, u.domega_c + p.lam * we + w2, u.m, u.I, u.b, u.r)
    z_next = (z.int_v + dt * ve, z.int_omega + dt * we, z.v_1 - dt * p.k2 * sg1, z.v_2 - dt * p.k2 * sg2)
    return tau_1, tau_2, z_next, (s1, s2)
