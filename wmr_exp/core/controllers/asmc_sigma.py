"""ASMC (18)-(23) with the sigma-modification of (22): inner loop ``asmc_sigma``.

The plain law (22) integrates ||s|| > 0 for ever in sampled data (the sampled sign term
never holds s at 0), so xi_hat drifts without bound. The sigma-modification (Ioannou &
Kokotovic, Adaptive Systems with Reduced Models, Springer, 1983; Ioannou & Sun, Robust
Adaptive Control, 1996, section 8.5, leakage) adds a leakage towards 0:

    xi_hat_i' = ||s|| phi_i - sigma_a xi_hat_i,   phi = (1, ||q||, ||q'||^2),   i = 0, 1, 2,

advanced by forward Euler (SPEC §3): xi_hat_i(k+1) = (1 - sigma_a dt) xi_hat_i(k) + dt ||s_k|| phi_i,k.
The surface (18), the torque (23) and d_hat = xi0 + xi1 ||q|| + xi2 ||q'||^2 are the paper's.

What it guarantees. With ||s|| <= S and phi_i <= Phi_i, xi_hat_i(t) <= max(xi_hat_i(0),
S Phi_i / sigma_a) (comparison lemma; the Euler recursion obeys the same bound when
sigma_a dt < 1), and with ||s|| = 0 it decays as exp(-sigma_a t), (1 - sigma_a dt)^k per
sample. The price is that V_1 of (24) gains the term -sigma_a xi_tilde^T xi_hat, so s is
only shown to converge to a residual set whose size grows with sigma_a ||xi||^2 (Ioannou &
Sun, section 8.5), not to 0 in finite time as Theorem 1 claims. It bounds xi_hat, not d_hat:
phi_1 = ||q|| grows with the distance from the world origin and the unwrapped heading.

``sigma_a`` (1/s): the leakage rate; 1 / sigma_a is the time constant with which xi_hat
forgets; 0 is the plain law (22).

Default sigma_a = 5 1/s, from its ladder (1-2-5 steps from 0.01 to 10 1/s) on the paper's
setup (scenario fixed, 60 s, dt = 1 ms). With the default measurement noise every
sigma_a <= 1 diverges, only later (25.1 s at 0.01, 38.2 s at 0.5, 47.4 s at 1); 2 holds,
at a peak torque of 892 N m (chatter_rms 117 N m); 5 is the smallest value that holds
with a post-transient peak torque below the start-up transient's 14.3 N m (7.5 N m,
chatter_rms 3.2 N m, iae_pos_post 0.0145 m s; the same on 5 seeds). Without noise 1 holds
(165 N m) and 2 and above hold as no_adapt does. Its leakage time constant, 0.2 s, is far
shorter than the 5 s transient: xi_hat forgets almost as fast as it learns. It delays the
divergence, no more: over 240 s sigma_a = 5 diverges at 89.6 s with noise and 101 s without,
as phi_1 = ||q|| and d_hat grow with the unwrapped heading; moved 100 m from the origin it
diverges at 5.1 s (2.4 s with noise). Under the main job's scenarios (``+sweep=repair``, 14
seeds, 60 s) no run diverges; under torque saturation 10 of 14 are lost.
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
class AsmcSigmaInner(AsmcGains):
    """ASMC (23) with the sigma-modification of (22): leakage ``sigma_a`` (1/s)."""

    sigma_a: float = num(5.0, ge=0.0, unit="1/s", search=(0.001, 10.0, "log"))
    xi_init: list = vector([0.0, 0.0, 0.0], 3, ge=0.0)


@scalar
def sigma_rate(ns, phi0, phi1, phi2, xi0, xi1, xi2, sigma_a):
    """xi_hat' = ||s|| phi - sigma_a xi_hat (componentwise)."""
    return ns * phi0 - sigma_a * xi0, ns * phi1 - sigma_a * xi1, ns * phi2 - sigma_a * xi2


@inner_loop("asmc_sigma", AsmcSigmaInner, state=STATE, init=initial_state, columns=COLUMNS)
def step(p, z, u):
    """Surface (18), torque (23) with sgn(s); xi_hat by the sigma-modification, forward Euler."""
    dt = u.dt
    ve0, we0, s1, s2 = surface(p, z, u)
    qn, dqn2 = posture_regressor(u)
    tau_1, tau_2, d_hat = switched_torque(p, u, s1, s2, sign(s1), sign(s2), z.xi_0, z.xi_1, z.xi_2, qn, dqn2)
    ns = sqrt(s1 * s1 + s2 * s2)
    r0, r1, r2 = sigma_rate(ns, 1.0, qn, dqn2, z.xi_0, z.xi_1, z.xi_2, p.sigma_a)
    z_next = integrals_next(p, z, u, ve0, we0) + (z.xi_0 + dt * r0, z.xi_1 + dt * r1, z.xi_2 + dt * r2)
    return tau_1, tau_2, z_next, (s1, s2, z.xi_0, z.xi_1, z.xi_2, d_hat)
