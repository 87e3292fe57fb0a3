"""Disturbance ``saturation``: each wheel torque clipped (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# tau_max is also the default torque authority, scenario.tau_authority
@disturbance("saturation", "each wheel torque clipped to ±tau_max")
@dataclass
class Saturation(Part):
    """Each wheel torque is clipped to [-tau_max, tau_max] (N m) before it reaches the plant
    (a larger ``scenario.scale`` is a tighter limit: tau_max / scale)."""

    tau_max: float = num(2.0, gt=0.0, unit="N m", magnitude="inverse")
    ranges: dict = ranges(tau_max=[1.5, 4.0])

    def apply(self, sc: Scenario, rng) -> None:
        sc.tau_max = min(sc.tau_max, self.tau_max)
