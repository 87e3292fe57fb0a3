"""The paper's adaptive sliding-mode torque loop (18)-(23), adaptation (22) or (31)-(33):
inner loop ``asmc``.

The surface (18), the torque (23) and the regressor of d_hat are compiled helpers that the
repairs of the adaptation (``asmc_sigma``, ``asmc_emod``, ``asmc_proj``, ``asmc_qe``,
``asmc_bl``: one module each) share: they keep (15), the surface and the rest of (23).
"""

from dataclasses import dataclass
from math import sqrt

from ..fields import choice, num, vector
from ..jit import scalar
from ..model import g_inverse, sig, sign
from .loop import inner_loop

ADAPTATION = ("plain", "deadzone", "frozen")  # (22) | (31)-(33) | xi_hat held at xi_init
ADAPT_PLAIN, ADAPT_DEADZONE, ADAPT_FROZEN = (ADAPTATION.index(m) for m in ADAPTATION)


@dataclass
class AsmcGains:
    """The gains of the surface (18) and the reaching law (23), the paper's section-5 values."""

    beta1: float = num(5.0, gt=0.0, search=(0.1, 50.0, "log"))
    beta2: float = num(1.0, gt=0.0, search=(0.1, 50.0, "log"))
    sigma1: float = num(2.0, gt=0.0, search=(0.01, 50.0, "log"))
    sigma2: float = num(1.0, gt=0.0, search=(0.01, 50.0, "log"))
    eps1: float = num(4.0 / 3.0, gt=0.0, search=(0.1, 2.0, "linear"))
    eps2: float = num(0.5, gt=0.0, search=(0.1, 2.0, "linear"))
    eta1: float = num(1.5, gt=0.0, search=(0.1, 2.0, "linear"))
    eta2: float = num(1.1, gt=0.0, search=(0.1, 2.0, "linear"))


@dataclass
class AsmcInner(AsmcGains):
    """ASMC (18)-(23) with the paper's section-5 gains. eps_i, eta_i default to the paper's
    simulated values, which lie outside the ranges 0 < eps_i, eta_i < 1 its proof assumes
    (SPEC §1); they are accepted. ``iota`` is the dead zone on ||s|| of (31)-(33)."""

    adaptation: str = choice("plain", ADAPTATION)
    iota: float = num(0.01, gt=0.0, search=(0.001, 0.5, "log"))
    xi_init: list = vector([0.0, 0.0, 0.0], 3, ge=0.0)


# surface integrals of sig^eps1(mu_e), sig^eps2(mu_e) per channel, mu_e(0), and xi_hat
STATE = ("int1_v", "int1_omega", "int2_v", "int2_omega", "v_e0", "omega_e0", "xi_0", "xi_1", "xi_2")
COLUMNS = ("s_1", "s_2", "xi_0", "xi_1", "xi_2", "d_hat")


@scalar
def switched_accel(ve, we, s1, s2, w1, w2, dv_c, dw_c, xi0, xi1, xi2, phi1, phi2,
                   beta1, beta2, sigma1, sigma2, eps1, eps2, eta1, eta2):
    """Wanted acceleration a in tau = G^-1 a, (23), with the switching direction w = (w1, w2)
    in place of sgn(s) (sgn(s) itself in (23); sat(s / phi_b) in the boundary layer):

    a = beta1 sig^eps1(mu_e) + beta2 sig^eps2(mu_e) + sigma1 ||s||^eta1 w
        + sigma2 ||s||^eta2 s + mu_c' + d_hat w,  d_hat = xi0 + xi1 phi1 + xi2 phi2.

    Returns (a_v, a_w, d_hat).
    """
    ns = sqrt(s1 * s1 + s2 * s2)
    d_hat = xi0 + xi1 * phi1 + xi2 * phi2
    k_sgn = sigma1 * ns ** eta1 + d_hat
    k_lin = sigma2 * ns ** eta2
    a_v = beta1 * sig(ve, eps1) + beta2 * sig(ve, eps2) + k_sgn * w1 + k_lin * s1 + dv_c
    a_w = beta1 * sig(we, eps1) + beta2 * sig(we, eps2) + k_sgn * w2 + k_lin * s2 + dw_c
    return a_v, a_w, d_hat


@scalar
def asmc_accel(ve, we, s1, s2, dv_c, dw_c, xi0, xi1, xi2, qn, dqn2,
               beta1, beta2, sigma1, sigma2, eps1, eps2, eta1, eta2):
    """Wanted acceleration a in tau = G^-1 a, (23):

    a = beta1 sig^eps1(mu_e) + beta2 sig^eps2(mu_e) + sigma1 ||s||^eta1 sgn(s)
        + sigma2 ||s||^eta2 s + mu_c' + d_hat sgn(s),  d_hat = xi0 + xi1 ||q|| + xi2 ||q'||^2.

    Returns (a_v, a_w, d_hat).
    """
    return switched_accel(ve, we, s1, s2, sign(s1), sign(s2), dv_c, dw_c, xi0, xi1, xi2, qn, dqn2,
                          beta1, beta2, sigma1, sigma2, eps1, eps2, eta1, eta2)


@scalar
def surface(p, z, u):
    """(v_e0, omega_e0, s_1, s_2): mu_e(0), taken at the first sample, and the surface (18)
    s = mu_e - mu_e(0) + beta1 int sig^eps1(mu_e) + beta2 int sig^eps2(mu_e)."""
    ve, we = u.v_e, u.omega_e
    ve0, we0 = (ve, we) if u.k == 0 else (z.v_e0, z.omega_e0)
    s1 = ve - ve0 + p.beta1 * z.int1_v + p.beta2 * z.int2_v
    s2 = we - we0 + p.beta1 * z.int1_omega + p.beta2 * z.int2_omega
    return ve0, we0, s1, s2


@scalar
def posture_regressor(u):
    """(||q||, ||q'||^2) of d_hat (21): theta unwrapped, ||q'||^2 = v^2 + omega^2 (SPEC §1)."""
    return sqrt(u.x * u.x + u.y * u.y + u.theta * u.theta), u.v * u.v + u.omega * u.omega


@scalar
def switched_torque(p, u, s1, s2, w1, w2, xi0, xi1, xi2, phi1, phi2):
    """(tau_1, tau_2, d_hat): (23) with switching direction w (:func:`switched_accel`), G^-1 of
    the controller's nominal model."""
    a_v, a_w, d_hat = switched_accel(u.v_e, u.omega_e, s1, s2, w1, w2, u.dv_c, u.domega_c, xi0, xi1, xi2,
                                     phi1, phi2, p.beta1, p.beta2, p.sigma1, p.sigma2, p.eps1, p.eps2,
                                     p.eta1, p.eta2)
    tau_1, tau_2 = g_inverse(a_v, a_w, u.m, u.I, u.b, u.r)
    return tau_1, tau_2, d_hat


@scalar
def integrals_next(p, z, u, ve0, we0):
    """The first six state values at t_{k+1}: the surface integrals advanced by forward Euler
    over dt (SPEC §3), and mu_e(0)."""
    ve, we, dt = u.v_e, u.omega_e, u.dt
    return (z.int1_v + dt * sig(ve, p.eps1), z.int1_omega + dt * sig(we, p.eps1),
            z.int2_v + dt * sig(ve, p.eps2), z.int2_omega + dt * sig(we, p.eps2), ve0, we0)


@scalar
def adaptation_rate(s1, s2, qn, dqn2, mode, iota):
    """xi_hat' by (22), the dead zone (31)-(33), or 0 when frozen (mode: an ADAPT_* code, int or float)."""
    ns = sqrt(s1 * s1 + s2 * s2)
    if mode == ADAPT_FROZEN or (mode == ADAPT_DEADZONE and ns < iota):
        return 0.0, 0.0, 0.0
    return ns, ns * qn, ns * dqn2


def initial_state(p) -> tuple:
    """Zero integrals, mu_e(0) set at the first sample, xi_hat(0) = xi_init (SPEC §1)."""
    return (0.0,) * 6 + tuple(p.xi_init)


@inner_loop("asmc", AsmcInner, state=STATE, init=initial_state, columns=COLUMNS)
def step(p, z, u):
    """Surface (18) (:func:`surface`), torque (23) tau = G^-1 a (:func:`asmc_accel`); the
    integrals and xi_hat (22)/(31)-(33) advance by forward Euler over dt (SPEC §3)."""
    dt = u.dt
    ve0, we0, s1, s2 = surface(p, z, u)
    qn, dqn2 = posture_regressor(u)
    tau_1, tau_2, d_hat = switched_torque(p, u, s1, s2, sign(s1), sign(s2), z.xi_0, z.xi_1, z.xi_2, qn, dqn2)
    r0, r1, r2 = adaptation_rate(s1, s2, qn, dqn2, p.adaptation, p.iota)
    z_next = integrals_next(p, z, u, ve0, we0) + (z.xi_0 + dt * r0, z.xi_1 + dt * r1, z.xi_2 + dt * r2)
    return tau_1, tau_2, z_next, (s1, s2, z.xi_0, z.xi_1, z.xi_2, d_hat)
