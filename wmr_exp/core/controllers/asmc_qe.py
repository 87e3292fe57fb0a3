"""ASMC (18)-(23) with the bound d_hat on the tracking error instead of the world posture:
inner loop ``asmc_qe``.

The paper's d_hat = xi0 + xi1 ||q|| + xi2 ||q'||^2 (21) measures ||q|| from the world
origin, with the unwrapped heading (SPEC §1): the same task moved in the world frame, or
run for longer on the circle, gets a larger switching gain, so the controller is not
translation invariant. Here the regressor is the tracking error (6) of the measured posture:

    d_hat = xi0 + xi1 ||q_e|| + xi2 ||q'||^2,   ||q_e|| = (x_e^2 + y_e^2 + theta_e^2)^(1/2),

theta_e wrapped to (-pi, pi], with the adaptation (22) (or (31)-(33), or frozen, as ``asmc``)
on phi = (1, ||q_e||, ||q'||^2):  xi_hat_0' = ||s||, xi_hat_1' = ||s|| ||q_e||, xi_hat_2' = ||s|| ||q'||^2.
The surface (18) and the rest of (23) are the paper's. Every signal it uses (the errors in
the robot's frame, v, omega, mu_c) is invariant to a translation of the task (SPEC §5).

The changed bound assumption. Assumption 2 (13) becomes
||d(q, q', q'')|| < xi_0 + xi_1 ||q_e|| + xi_2 ||q'||^2: the lumped disturbance may grow with
the tracking error and the speed, no longer with the distance from the world origin or
the number of turns. Any d that (13) bounds with xi_1 = 0 (a disturbance that does not
depend on where the robot is: forces, friction, mismatch acting through mu') satisfies it;
a disturbance that grows with the absolute position (a field fixed in the world) does not.
The proof of Theorem 1 uses the regressor only as a known signal >= 0, so (24)-(27) hold
unchanged with ||q_e|| in place of ||q||. The drift of (22) in sampled data is not
addressed: xi_hat still integrates ||s|| > 0.

Default: the plain adaptation (22), the paper's law, since this repair changes the
regressor only. On the paper's setup (60 s, dt = 1 ms) the runs are the same to round-off
at every frame offset from 0 to 100 m, with or without the default measurement noise.
Without noise it holds (chatter_rms 0.037 N m; also over 240 s). With noise it holds 60 s
(peak torque 16.1 N m, chatter_rms 9.0 N m, on 5 seeds) and up to 8 times the noise (204 N m),
but xi_hat still drifts (d_hat 45 at 60 s, mostly xi2 ||q'||^2) and over 240 s the run
diverges at 194 s. With the dead zone (``adaptation=deadzone``, ``iota=0.1``) it holds
240 s under the default noise. Under the main job's scenarios (``+sweep=repair``) no run
diverges; under torque saturation 12 of 14 are lost, as with paper. paper itself diverges at
33.0, 30.2, 14.7 and 1.5 s at offsets 0, 10, 30 and 100 m (no noise).
"""

from dataclasses import dataclass
from math import sqrt

from ..jit import scalar
from ..model import sign
from .asmc import COLUMNS, STATE, AsmcInner, adaptation_rate, initial_state, integrals_next, surface, \
    switched_torque
from .loop import inner_loop


@dataclass
class AsmcQeInner(AsmcInner):
    """ASMC (23) with d_hat on the tracking error, xi0 + xi1 ||q_e|| + xi2 ||q'||^2; the
    adaptation as in ``asmc`` (plain (22) by default)."""


@scalar
def error_regressor(u):
    """(||q_e||, ||q'||^2): the tracking error (6) with the wrapped theta_e, and v^2 + omega^2."""
    return sqrt(u.x_e * u.x_e + u.y_e * u.y_e + u.theta_e * u.theta_e), u.v * u.v + u.omega * u.omega


@inner_loop("asmc_qe", AsmcQeInner, state=STATE, init=initial_state, columns=COLUMNS)
def step(p, z, u):
    """Surface (18), torque (23) with d_hat on ||q_e||; xi_hat by (22)/(31)-(33), forward Euler."""
    dt = u.dt
    ve0, we0, s1, s2 = surface(p, z, u)
    qen, dqn2 = error_regressor(u)
    tau_1, tau_2, d_hat = switched_torque(p, u, s1, s2, sign(s1), sign(s2), z.xi_0, z.xi_1, z.xi_2, qen, dqn2)
    r0, r1, r2 = adaptation_rate(s1, s2, qen, dqn2, p.adaptation, p.iota)
    z_next = integrals_next(p, z, u, ve0, we0) + (z.xi_0 + dt * r0, z.xi_1 + dt * r1, z.xi_2 + dt * r2)
    return tau_1, tau_2, z_next, (s1, s2, z.xi_0, z.xi_1, z.xi_2, d_hat)
