"""Disturbance ``sinusoidal``: the paper's sinusoidal force and torque (SPEC §5)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# ranges: A up to 10 % (force) and 40 % (torque) of the authority; w 0.08-1.9 Hz
@disturbance("sinusoidal", "τ̄_d = (A sin(ωt + φ), A cos(ωt + φ)) (force in N, torque in N·m)")
@dataclass
class Sinusoidal(Part):
    """tau_d_bar = (A sin(w t + phase), A cos(w t + phase)) (SPEC §5, phase 0 the paper's);
    A in N and N m, w in rad/s, phase in rad."""

    A: float = num(1.0, unit="N, N m", magnitude="linear")
    w: float = num(1.0, unit="rad/s")
    phase: float = num(0.0, unit="rad")
    ranges: dict = ranges(A=[2.0, 8.0], w=[0.5, 12.0], phase=[0.0, 2 * math.pi])

    def apply(self, sc: Scenario, rng) -> None:
        arg = self.w * sc.t_half + self.phase
        sc.d_ext[:, 0] += self.A * np.sin(arg)
        sc.d_ext[:, 1] += self.A * np.cos(arg)
