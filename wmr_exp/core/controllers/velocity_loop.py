"""Plain velocity loop with no robust term (the Kanayama baseline's inner loop)."""

from ..jit import scalar


@scalar
def velocity_accel(ve, we, dv_c, dw_c, k_p):
    """a = mu_c' + K_p mu_e, tau = G^-1 a."""
    return dv_c + k_p * ve, dw_c + k_p * we
