"""Classic sliding-mode velocity loop: linear surface, constant-gain reaching law, with an
optional boundary layer: inner loop ``smc`` (SPEC §4).

    s   = mu_e + lambda int mu_e dt
    tau = G^-1 (mu_c' + lambda mu_e + K sgn(s))           (phi = 0)
    tau = G^-1 (mu_c' + lambda mu_e + K sat(s / phi))     (boundary layer of width phi > 0)

With the boundary layer (Slotine & Li, Applied Nonlinear Control, 1991, section 7.3) the
switching is replaced by a high-gain linear law inside |s_i| <= phi: no chattering, at the
price of s converging only to the layer. Since s' = mu_e' + lambda mu_e and mu_e' =
mu_c' - mu', the nominal plant under this law has s_i' = -K sat(s_i / phi) - delta_i for a
disturbance acceleration delta_i; for |delta_i| <= D < K, |s_i| decreases at a rate
>= K - D outside the layer and, inside, s_i settles at |s_i| <= phi D / K: |s_i| is
ultimately within phi.
"""

from dataclasses import dataclass

from ..fields import num
from ..jit import scalar
from ..model import g_inverse, sign
from .loop import inner_loop


@dataclass
class SmcInner:
    """Classic SMC: lambda (1/s), K (m/s^2 and rad/s^2), boundary-layer width phi (0 = sign)."""

    lam: float = num(5.0, gt=0.0, unit="1/s", search=(0.1, 50.0, "log"))
    k: float = num(2.0, ge=0.0, unit="m/s^2", search=(0.01, 50.0, "log"))
    phi: float = num(0.0, ge=0.0, unit="m/s, rad/s", search=(0.001, 1.0, "log"))


@scalar
def sat_or_sign(z, phi):
    """sign(z), or the boundary-layer saturation sat(z / phi) when phi > 0."""
    if phi > 0.0:
        u = z / phi
        return 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)
    return sign(z)


@scalar
def smc_accel(ve, we, s1, s2, dv_c, dw_c, lam, k, phi):
    """a = mu_c' + lambda mu_e + K sgn(s) (or K sat(s / phi)), tau = G^-1 a."""
    return (dv_c + lam * ve + k * sat_or_sign(s1, phi),
            dw_c + lam * we + k * sat_or_sign(s2, phi))


@inner_loop("smc", SmcInner, state=("int_v", "int_omega"), columns=("s_1", "s_2"))
def step(p, z, u):
    """s = mu_e + lambda int mu_e dt (the integral by forward Euler), tau = G^-1 a."""
    ve, we = u.v_e, u.omega_e
    s1 = ve + p.lam * z.int_v
    s2 = we + p.lam * z.int_omega
    a_v, a_w = smc_accel(ve, we, s1, s2, u.dv_c, u.domega_c, p.lam, p.k, p.phi)
    tau_1, tau_2 = g_inverse(a_v, a_w, u.m, u.I, u.b, u.r)
    return tau_1, tau_2, (z.int_v + u.dt * ve, z.int_omega + u.dt * we), (s1, s2)
