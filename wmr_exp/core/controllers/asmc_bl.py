"""ASMC (18)-(23) with a boundary layer in place of sgn(s): inner loop ``asmc_bl``.

The boundary layer (Slotine & Li, Applied Nonlinear Control, 1991, section 7.3) replaces
the discontinuous switching of (23) by a continuous one. The paper's sgn(s) is the
elementwise sign (sign(s_1), sign(s_2)) (21), so its continuous version is the elementwise
saturation, with one width phi_b for both channels (in m/s for s_1, rad/s for s_2):

    sat(s / phi_b) = (sat(s_1 / phi_b), sat(s_2 / phi_b)),  sat(z) = z if |z| <= 1, sign(z) otherwise,

in both of (23)'s switching terms:

    tau = G^-1 (beta1 sig^eps1(mu_e) + beta2 sig^eps2(mu_e) + sigma1 ||s||^eta1 sat(s / phi_b)
                + sigma2 ||s||^eta2 s + mu_c' + d_hat sat(s / phi_b)).

Outside the layer (|s_i| > phi_b) it is (23); inside, the switching term of channel i is
the linear (sigma1 ||s||^eta1 + d_hat) s_i / phi_b. phi_b = 0 is sgn(s), i.e. ``asmc``.
The adaptation is (22) (or (31)-(33), or frozen, as ``asmc``), on ||s||.

What it guarantees. On the nominal plant s' = -(sigma1 ||s||^eta1 + d_hat) sat(s / phi_b)
- sigma2 ||s||^eta2 s, so V_0 = ||s||^2 / 2 of (26) is non-increasing and the layer
|s_i| <= phi_b is invariant; with a disturbance acceleration |delta_i| <= D < d_hat, s ends
within |s_i| <= phi_b D / d_hat (Slotine & Li, section 7.3), not at 0: Theorem 1's finite-time
reaching becomes reaching a band of width phi_b. Inside the layer ||s|| > 0 for good, so the
plain law (22) keeps integrating it: the layer alone does not stop the drift of xi_hat,
and the layer's slope d_hat / phi_b rises with it until the sampled loop (gain x dt of
order 1) is unstable.

Default phi_b = 0.1 (m/s, rad/s): the smallest value of its ladder (1-2-5 steps from 0.001
to 5) above the largest ||s|| the default measurement noise drives a loop that does not
adapt to (0.074-0.088 over 60 s at dt = 0.2-2 ms), so that noise alone stays inside the
layer. On the paper's setup (60 s, dt = 1 ms) without noise every width holds, as no_adapt
does (chatter_rms 1.9e-4 N m). With the default noise every width up to 1 diverges, only
later (24.7 s at 0.001, 28.6 s at 0.1 on 5 seeds, 53.6 s at 1): the layer stops the
chattering, not the drift of (22). Widths of 2 and 5 hold 60 s with layers as wide as the
reference speed; 3 diverges at 77 s over 240 s. Under the main job's scenarios it diverges
on 14 of 14 seeds with measurement noise, 10 with a step, 12 with a sinusoid, 8 with the
combination.
"""

from dataclasses import dataclass

from ..fields import num
from .asmc import COLUMNS, STATE, AsmcInner, adaptation_rate, initial_state, integrals_next, \
    posture_regressor, surface, switched_torque
from .classic_smc import sat_or_sign
from .loop import inner_loop


@dataclass
class AsmcBlInner(AsmcInner):
    """ASMC (23) with sat(s / ``phi_b``) for sgn(s) (m/s for s_1, rad/s for s_2; 0 = sgn(s))."""

    phi_b: float = num(0.1, ge=0.0, unit="m/s, rad/s", search=(0.001, 1.0, "log"))


@inner_loop("asmc_bl", AsmcBlInner, state=STATE, init=initial_state, columns=COLUMNS)
def step(p, z, u):
    """Surface (18), torque (23) with sat(s / phi_b); xi_hat by (22)/(31)-(33), forward Euler."""
    dt = u.dt
    ve0, we0, s1, s2 = surface(p, z, u)
    qn, dqn2 = posture_regressor(u)
    w1, w2 = sat_or_sign(s1, p.phi_b), sat_or_sign(s2, p.phi_b)
    tau_1, tau_2, d_hat = switched_torque(p, u, s1, s2, w1, w2, z.xi_0, z.xi_1, z.xi_2, qn, dqn2)
    r0, r1, r2 = adaptation_rate(s1, s2, qn, dqn2, p.adaptation, p.iota)
    z_next = integrals_next(p, z, u, ve0, we0) + (z.xi_0 + dt * r0, z.xi_1 + dt * r1, z.xi_2 + dt * r2)
    return tau_1, tau_2, z_next, (s1, s2, z.xi_0, z.xi_1, z.xi_2, d_hat)
