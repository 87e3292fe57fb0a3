"""Disturbance ``measurement_noise``: white noise on the measured q and mu, seeded (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# What makes plain adaptation drift (the dead-zone ablation).
@disturbance("measurement_noise", "white noise on the measured q and μ, seeded")
@dataclass
class MeasurementNoise(Part):
    """White Gaussian noise on the measured (x, y, theta, v, omega), one draw per control sample."""

    std_pos: float = num(0.002, ge=0.0, unit="m", magnitude="linear")
    std_theta: float = num(0.002, ge=0.0, unit="rad", magnitude="linear")
    std_v: float = num(0.01, ge=0.0, unit="m/s", magnitude="linear")
    std_w: float = num(0.01, ge=0.0, unit="rad/s", magnitude="linear")
    ranges: dict = ranges(std_pos=[0.001, 0.005], std_theta=[0.001, 0.005], std_v=[0.005, 0.02], std_w=[0.005, 0.02])

    def stochastic(self):
        return any(v > 0 for v in (self.std_pos, self.std_theta, self.std_v, self.std_w))

    def apply(self, sc: Scenario, rng) -> None:
        std = np.array([self.std_pos, self.std_pos, self.std_theta, self.std_v, self.std_w])
        draw = rng.standard_normal((sc.n, 5)) * std
        sc.noise = draw if sc.noise is None else sc.noise + draw
