"""Classic sliding-mode velocity loop: linear surface, constant-gain reaching law."""

from ..jit import scalar
from ..model import sign


@scalar
def sat_or_sign(z, phi):
    """sign(z), or the boundary-layer saturation sat(z / phi) when phi > 0."""
    if phi > 0.0:
        u = z / phi
        return 1.0 if u > 1.0 else (-1.0 if u < -1.0 else u)
    return sign(z)


@scalar
def smc_accel(ve, we, s1, s2, dv_c, dw_c, lam, k, phi):
    """s = mu_e + lambda int mu_e dt; a = mu_c' + lambda mu_e + K sgn(s), tau = G^-1 a."""
    return (dv_c + lam * ve + k * sat_or_sign(s1, phi),
            dw_c + lam * we + k * sat_or_sign(s2, phi))
