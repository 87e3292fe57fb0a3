"""Disturbance ``param_mismatch``: the plant's true m, I, r scaled (SPEC §5)."""

from __future__ import annotations

from dataclasses import dataclass

from ..fields import num, ranges
from .base import Part, Scenario, disturbance


# ranges: true mass 2-8 kg, inertia 1.25-5 kg m^2, wheel radius +-10 %
@disturbance("param_mismatch", "the plant's true m, I, r scaled (ΔM̄ ≠ 0)")
@dataclass
class ParamMismatch(Part):
    """True m, I, r scaled; a scale left null is drawn uniformly in [1 - bound, 1 + bound]
    (the bounds are this part's distribution: it draws on every seed, randomize or not)."""

    bound_m: float = num(0.2, ge=0.0, le=0.9, magnitude="bound")
    bound_I: float = num(0.2, ge=0.0, le=0.9, magnitude="bound")
    bound_r: float = num(0.05, ge=0.0, le=0.9, magnitude="bound")
    m_scale: float | None = num(None, gt=0.0, optional=True, magnitude="deviation")
    I_scale: float | None = num(None, gt=0.0, optional=True, magnitude="deviation")
    r_scale: float | None = num(None, gt=0.0, optional=True, magnitude="deviation")
    ranges: dict = ranges(m_scale=[0.5, 2.0], I_scale=[0.5, 2.0], r_scale=[0.9, 1.1])

    def stochastic(self):
        return any(getattr(self, f"{k}_scale") is None and getattr(self, f"bound_{k}") > 0 for k in ("m", "I", "r"))

    def apply(self, sc: Scenario, rng) -> None:
        scales = {}
        for key in ("m", "I", "r"):  # always draw all three: fixed stream use
            drawn = rng.uniform(-1.0, 1.0)
            given = getattr(self, f"{key}_scale")
            scales[key] = float(given) if given is not None else 1.0 + getattr(self, f"bound_{key}") * drawn
        sc.m_true *= scales["m"]
        sc.i_true *= scales["I"]
        sc.r_true *= scales["r"]
        return {f"{k}_scale": v for k, v in scales.items()}
