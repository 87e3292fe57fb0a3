"""The paper's adaptive sliding-mode torque loop (18)-(23), adaptation (22) or (31)-(33)."""

from math import sqrt

from ..jit import scalar
from ..model import sig, sign

ADAPT_PLAIN, ADAPT_DEADZONE, ADAPT_FROZEN = 0, 1, 2


@scalar
def asmc_accel(ve, we, s1, s2, dv_c, dw_c, xi0, xi1, xi2, qn, dqn2,
               beta1, beta2, sigma1, sigma2, eps1, eps2, eta1, eta2):
    """Wanted acceleration a in tau = G^-1 a, (23).

    a = beta1 sig^eps1(mu_e) + beta2 sig^eps2(mu_e) + sigma1 ||s||^eta1 sgn(s)
        + sigma2 ||s||^eta2 s + mu_c' + d_hat sgn(s),  d_hat = xi0 + xi1 ||q|| + xi2 ||q'||^2.

    Returns (a_v, a_w, d_hat).
    """
    ns = sqrt(s1 * s1 + s2 * s2)
    d_hat = xi0 + xi1 * qn + xi2 * dqn2
    k_sgn = sigma1 * ns ** eta1 + d_hat
    k_lin = sigma2 * ns ** eta2
    a_v = beta1 * sig(ve, eps1) + beta2 * sig(ve, eps2) + k_sgn * sign(s1) + k_lin * s1 + dv_c
    a_w = beta1 * sig(we, eps1) + beta2 * sig(we, eps2) + k_sgn * sign(s2) + k_lin * s2 + dw_c
    return a_v, a_w, d_hat


@scalar
def adaptation_rate(s1, s2, qn, dqn2, mode, iota):
    """xi_hat' by (22), the dead zone (31)-(33), or 0 when frozen (mode: an ADAPT_* code, int or float)."""
    ns = sqrt(s1 * s1 + s2 * s2)
    if mode == ADAPT_FROZEN or (mode == ADAPT_DEADZONE and ns < iota):
        return 0.0, 0.0, 0.0
    return ns, ns * qn, ns * dqn2
