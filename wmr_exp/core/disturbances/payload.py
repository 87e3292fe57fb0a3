"""Disturbance ``payload``: a payload added at a time (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# ranges: dm 50-200 % of m, dI 20-100 % of I. On the constant-speed circle mu' ~ 0 after the
# transient, so a mass change alone barely acts there; it matters where the reference accelerates.
@disturbance("payload", "mass dm and inertia dI added at t0 (ΔM̄ steps)")
@dataclass
class Payload(Part):
    """A payload of mass dm (kg) and inertia dI (kg m^2) is added at t0 (s)."""

    t0: float = num(10.0, ge=0.0, unit="s")
    dm: float = num(2.0, ge=0.0, unit="kg", magnitude="linear")
    dI: float = num(0.5, ge=0.0, unit="kg m^2", magnitude="linear")
    ranges: dict = ranges(t0=[10.0, 40.0], dm=[2.0, 8.0], dI=[0.5, 2.5])

    def onset(self):
        return self.t0 if self.t0 > 0 else None

    def apply(self, sc: Scenario, rng) -> None:
        on = sc.t_half >= self.t0
        sc.m_true[on] += self.dm
        sc.i_true[on] += self.dI
