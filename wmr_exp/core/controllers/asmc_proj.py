"""ASMC (18)-(23) with the plain law (22) projected onto a box: inner loop ``asmc_proj``.

Parameter projection (Ioannou & Sun, Robust Adaptive Control, 1996, section 8.5, projection;
Slotine & Li, Applied Nonlinear Control, 1991, chapter 8) keeps each estimate in a known
set: here the box 0 <= xi_hat_i <= xi_max, i = 0, 1, 2. In continuous time the projected
law is (22), xi_hat_i' = ||s|| phi_i with phi = (1, ||q||, ||q'||^2), wherever xi_hat_i is
inside the box or the rate points into it, and 0 on a face with the rate pointing out.
Sampled, the forward-Euler step of (22) (SPEC §3) is projected onto the box:

    xi_hat_i(k+1) = min(max(xi_hat_i(k) + dt ||s_k|| phi_i,k, 0), xi_max),

which is the Euclidean projection of the Euler step (the box is a product of intervals)
and, where the step stays inside, (22) itself, to the bit. The surface (18), the torque
(23) and d_hat are the paper's; xi_init is projected at the first step.

What it guarantees. The estimates never leave the box, whatever the noise or the time
step. Since (22)'s rates are >= 0, the lower face is reached only from a negative start,
which the configuration forbids. Theorem 1's argument stands if the true xi_i <= xi_max
(the projection does not increase V_1 of (24): Ioannou & Sun, section 8.5). It bounds
xi_hat, not d_hat: d_hat <= xi_max (1 + ||q|| + ||q'||^2) still grows with ||q||.

``xi_max``: the same upper bound for the three estimates, in the units (13) leaves to each.

Default xi_max = 0.5, from its ladder (1-2-5 steps from 0.01 to 100) on the paper's setup
(scenario fixed, 60 s, dt = 1 ms). No run diverges within 60 s up to xi_max = 50, but the
torque grows with the box (peak 23.9 N m at 1, 249 N m at 10, 2.3 kN m at 50), and 100
diverges as paper does (33.2 s; 26.2 s with the default measurement noise): the box then
holds the drift's whole range. 0.5 is the largest value whose post-transient peak torque
stays below the start-up transient's 14.3 N m (12.0 N m with noise, 11.8 without;
chatter_rms 8.2 N m; the same on 5 seeds). Over 240 s it holds, at 43.8 N m (chatter_rms
28 N m): d_hat <= xi_max (1 + ||q|| + ||q'||^2) grows with the unwrapped heading. Whether a
box this small covers the main job's disturbances is what ``+sweep=repair`` shows: no run of
its 14 seeds x 7 scenarios diverges (10 of 14 lost under torque saturation). Moved 100 m from
the origin it holds 60 s at 21.7 N m.
"""

from dataclasses import dataclass

from ..fields import num, vector
from ..jit import scalar
from ..model import sign
from .asmc import ADAPT_PLAIN, COLUMNS, STATE, AsmcGains, adaptation_rate, initial_state, integrals_next, \
    posture_regressor, surface, switched_torque
from .loop import inner_loop


@dataclass
class AsmcProjInner(AsmcGains):
    """ASMC (23) with (22) projected onto 0 <= xi_hat_i <= ``xi_max``."""

    xi_max: float = num(0.5, gt=0.0, search=(0.01, 100.0, "log"))
    xi_init: list = vector([0.0, 0.0, 0.0], 3, ge=0.0)


@scalar
def project(xi, lo, hi):
    """xi clipped to [lo, hi] (the Euclidean projection onto the interval)."""
    return hi if xi > hi else (lo if xi < lo else xi)


@inner_loop("asmc_proj", AsmcProjInner, state=STATE, init=initial_state, columns=COLUMNS)
def step(p, z, u):
    """Surface (18), torque (23) with sgn(s); the Euler step of (22) projected onto the box."""
    dt = u.dt
    ve0, we0, s1, s2 = surface(p, z, u)
    qn, dqn2 = posture_regressor(u)
    tau_1, tau_2, d_hat = switched_torque(p, u, s1, s2, sign(s1), sign(s2), z.xi_0, z.xi_1, z.xi_2, qn, dqn2)
    r0, r1, r2 = adaptation_rate(s1, s2, qn, dqn2, ADAPT_PLAIN, 0.0)
    z_next = integrals_next(p, z, u, ve0, we0) + (project(z.xi_0 + dt * r0, 0.0, p.xi_max),
                                                  project(z.xi_1 + dt * r1, 0.0, p.xi_max),
                                                  project(z.xi_2 + dt * r2, 0.0, p.xi_max))
    return tau_1, tau_2, z_next, (s1, s2, z.xi_0, z.xi_1, z.xi_2, d_hat)
