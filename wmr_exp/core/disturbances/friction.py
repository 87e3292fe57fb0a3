"""Disturbance ``friction``: viscous and Coulomb friction (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# ranges: viscous 2-8 N at v_r = 2 m/s; viscous_w at omega_r = 1 rad/s
@disturbance("friction", "viscous and Coulomb friction on v and ω")
@dataclass
class Friction(Part):
    """Viscous and Coulomb friction on v and omega, added to tau_d_bar."""

    viscous: float = num(0.5, ge=0.0, unit="N s/m", magnitude="linear")
    coulomb: float = num(0.2, ge=0.0, unit="N", magnitude="linear")
    viscous_w: float = num(0.1, ge=0.0, unit="N m s", magnitude="linear")
    coulomb_w: float = num(0.05, ge=0.0, unit="N m", magnitude="linear")
    ranges: dict = ranges(viscous=[1.0, 4.0], coulomb=[0.5, 2.0], viscous_w=[0.2, 1.0], coulomb_w=[0.1, 0.5])

    def apply(self, sc: Scenario, rng) -> None:
        sc.friction += (self.viscous, self.coulomb, self.viscous_w, self.coulomb_w)
