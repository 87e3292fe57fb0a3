"""ASMC (18)-(23) with the e-modification of (22): inner loop ``asmc_emod``.

The e-modification (Narendra & Annaswamy, "A new adaptive law for robust adaptation
without persistent excitation", IEEE TAC 32(2), 1987) scales the leakage of the
sigma-modification by the error that drives the adaptation, here ||s||:

    xi_hat_i' = ||s|| (phi_i - sigma_e xi_hat_i),   phi = (1, ||q||, ||q'||^2),   i = 0, 1, 2,

advanced by forward Euler (SPEC §3): xi_hat_i(k+1) = xi_hat_i(k) + dt ||s_k|| (phi_i,k - sigma_e xi_hat_i(k)).
The surface (18), the torque (23) and d_hat = xi0 + xi1 ||q|| + xi2 ||q'||^2 are the paper's.

What it guarantees. Where ||s|| = 0 nothing leaks (the estimate is kept, unlike
sigma-modification); where ||s|| > 0 each xi_hat_i moves towards phi_i / sigma_e, so
xi_hat_i(t) <= max(xi_hat_i(0), max_t phi_i / sigma_e) whatever ||s|| is (the Euler
recursion too while dt ||s|| sigma_e <= 1), and with a constant phi the fixed point is
xi_hat_i = phi_i / sigma_e. Sampled, the leakage is a stiff term: the Euler step multiplies
xi_hat_i - phi_i / sigma_e by 1 - dt ||s|| sigma_e, so xi_hat oscillates in sign and grows
once dt ||s|| sigma_e > 2. As for sigma-modification, s is only shown to reach a residual
set, not 0 in finite time (Theorem 1). The bound follows phi: xi_hat_1 tends to
||q|| / sigma_e, so d_hat = xi0 + xi1 ||q|| + ... grows like ||q||^2 / sigma_e with the
distance from the world origin and the unwrapped heading.

``sigma_e``: the leakage gain, in the units of phi_i / xi_hat_i of the paper's law (which
sets the adaptation gain to 1 in whatever units); 0 is the plain law (22).

Default sigma_e = 100, from its ladder (1-2-5 steps from 0.1 to 1000) on the paper's setup
(scenario fixed, 60 s, dt = 1 ms). sigma_e <= 0.5 diverges (26.3-48.8 s with the default
measurement noise, 33.5-46.8 s without). From 1 on no run diverges within 60 s, at a peak
torque that falls as 1 / sigma_e from 1.7 kN m (chatter_rms 690 N m) at 1; 100 is the
smallest value whose post-transient peak torque stays below the start-up transient's
14.3 N m (13.5 N m with noise, 13.2 without; chatter_rms 6.8 N m; the same on 5 seeds). The
bound grows as ||q||^2 / sigma_e: over 240 s the same preset needs 205 N m (chatter_rms
101 N m), so it holds at a torque that keeps rising with time. Where the torque cannot
follow (the main job's saturation scenario, tau_max 1.5-4 N m) ||s|| reaches 20-100 and
dt ||s|| sigma_e passes 2: 10 of 14 seeds diverge within 1.2-4.4 s, where no_adapt is lost
but finite. Moved 100 m from the origin it holds 60 s at 48 N m.
"""

from dataclasses import dataclass
from math import sqrt

from ..fields import num, vector
from ..jit import scalar
from ..model import sign
from .asmc import COLUMNS, STATE, AsmcGains, initial_state, integrals_next, posture_regressor, surface, \
    switched_torque
from .loop import inner_loop


@dataclass
class AsmcEmodInner(AsmcGains):
    """ASMC (23) with the e-modification of (22): leakage gain ``sigma_e``."""

    sigma_e: float = num(100.0, ge=0.0, search=(0.01, 1000.0, "log"))
    xi_init: list = vector([0.0, 0.0, 0.0], 3, ge=0.0)


@scalar
def emod_rate(ns, phi0, phi1, phi2, xi0, xi1, xi2, sigma_e):
    """xi_hat' = ||s|| (phi - sigma_e xi_hat) (componentwise)."""
    return ns * (phi0 - sigma_e * xi0), ns * (phi1 - sigma_e * xi1), ns * (phi2 - sigma_e * xi2)


@inner_loop("asmc_emod", AsmcEmodInner, state=STATE, init=initial_state, columns=COLUMNS)
def step(p, z, u):
    """Surface (18), torque (23) with sgn(s); xi_hat by the e-modification, forward Euler."""
    dt = u.dt
    ve0, we0, s1, s2 = surface(p, z, u)
    qn, dqn2 = posture_regressor(u)
    tau_1, tau_2, d_hat = switched_torque(p, u, s1, s2, sign(s1), sign(s2), z.xi_0, z.xi_1, z.xi_2, qn, dqn2)
    r0, r1, r2 = emod_rate(sqrt(s1 * s1 + s2 * s2), 1.0, qn, dqn2, z.xi_0, z.xi_1, z.xi_2, p.sigma_e)
    z_next = integrals_next(p, z, u, ve0, we0) + (z.xi_0 + dt * r0, z.xi_1 + dt * r1, z.xi_2 + dt * r2)
    return tau_1, tau_2, z_next, (s1, s2, z.xi_0, z.xi_1, z.xi_2, d_hat)
