"""Disturbance ``step``: a step of force and torque (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# ranges: t0 after the transient, inside a 60 s horizon; F, T 5-20 % of the authority (80 N, 20 N m)
@disturbance("step", "a step of force F and torque T at t0")
@dataclass
class Step(Part):
    """A step of force F (N) and torque T (N m) at time t0 (s)."""

    t0: float = num(5.0, ge=0.0, unit="s")
    F: float = num(2.0, unit="N", magnitude="linear")
    T: float = num(1.0, unit="N m", magnitude="linear")
    ranges: dict = ranges(t0=[10.0, 40.0], F=[4.0, 16.0], T=[1.0, 4.0])

    def onset(self):
        return self.t0 if self.t0 > 0 else None

    def apply(self, sc: Scenario, rng) -> None:
        sc.d_ext[sc.t_half >= self.t0] += (self.F, self.T)
