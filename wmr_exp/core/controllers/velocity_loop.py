"""Plain velocity loop with no robust term (the Kanayama baseline's inner loop, SPEC §4):
inner loop ``velocity``."""

from dataclasses import dataclass

from ..fields import num
from ..jit import scalar
from ..model import g_inverse
from .loop import inner_loop


@dataclass
class VelocityInner:
    """Plain velocity loop gain K_p (1/s)."""

    k_p: float = num(10.0, gt=0.0, unit="1/s", search=(0.5, 200.0, "log"))


@scalar
def velocity_accel(ve, we, dv_c, dw_c, k_p):
    """a = mu_c' + K_p mu_e, tau = G^-1 a."""
    return dv_c + k_p * ve, dw_c + k_p * we


@inner_loop("velocity", VelocityInner)
def step(p, z, u):
    """tau = G^-1 (mu_c' + K_p mu_e); no state, no sliding variable."""
    a_v, a_w = velocity_accel(u.v_e, u.omega_e, u.dv_c, u.domega_c, p.k_p)
    tau_1, tau_2 = g_inverse(a_v, a_w, u.m, u.I, u.b, u.r)
    return tau_1, tau_2, z, ()
