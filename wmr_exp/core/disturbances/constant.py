"""Disturbance ``constant``: a constant force and torque from a start time (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# ranges: F 2.5-10 % of the authority 2 tau_a / r = 80 N, T 2.5-10 % of 2 b tau_a / r = 20 N m
@disturbance("constant", "a constant force F and torque T from t_start")
@dataclass
class Constant(Part):
    """Constant force F (N) and torque T (N m) from t_start (s) on."""

    F: float = num(1.0, unit="N", magnitude="linear")
    T: float = num(0.5, unit="N m", magnitude="linear")
    t_start: float = num(0.0, ge=0.0, unit="s")
    ranges: dict = ranges(F=[2.0, 8.0], T=[0.5, 2.0])

    def onset(self):
        return self.t_start if self.t_start > 0 else None

    def apply(self, sc: Scenario, rng) -> None:
        on = sc.t_half >= self.t_start
        sc.d_ext[on] += (self.F, self.T)
