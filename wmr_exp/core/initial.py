"""The task's placement: the initial condition drawn around q(0), and the frame offset (SPEC §5).

Both act on the simulator's inputs only (the reference array and the initial state); the
engines do not know about them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .disturbances import part_rng
from .fields import num

#: Name of the initial condition's own random stream (next to the disturbance parts').
IC_STREAM = "initial_condition"


def initial_offsets(seed: int, pos: float, heading: float) -> dict:
    """Offsets of (x(0), y(0), theta(0)) drawn uniformly in [-pos, pos]^2 x [-heading, heading].

    Parameters
    ----------
    seed : int
        The run's seed; the draws come from the stream :data:`IC_STREAM`.
    pos : float
        Half-width of the position offsets in m (0: none drawn).
    heading : float
        Half-width of the heading offset in rad (0: none drawn).

    Returns
    -------
    dict
        ``{"dx", "dy", "dtheta"}`` for what was drawn (empty when both widths are 0).
    """
    if pos <= 0 and heading <= 0:
        return {}
    u = part_rng(seed, IC_STREAM).uniform(-1.0, 1.0, size=3)  # always three draws: a fixed stream use
    out = {}
    if pos > 0:
        out.update(dx=float(pos * u[0]), dy=float(pos * u[1]))
    if heading > 0:
        out["dtheta"] = float(heading * u[2])
    return out


def initial_state(q0, mu0, offsets: dict, frame: tuple[float, float]) -> np.ndarray:
    """``(x, y, theta, v, omega)`` at t = 0: q(0) plus the drawn offsets and the frame offset."""
    return np.array([q0[0] + offsets.get("dx", 0.0) + frame[0], q0[1] + offsets.get("dy", 0.0) + frame[1],
                     q0[2] + offsets.get("dtheta", 0.0), mu0[0], mu0[1]], dtype=float)


def shift_reference(ref: np.ndarray, frame: tuple[float, float]) -> np.ndarray:
    """The reference array (columns x_r, y_r, ...) moved by the frame offset, in place."""
    if frame[0] or frame[1]:
        ref[:, 0] += frame[0]
        ref[:, 1] += frame[1]
    return ref


@dataclass
class ScenarioConfig:
    """How a seed places and draws the task (SPEC §5): the disturbance parts' draws, their size,
    the initial condition's distribution around plant.q0, and the frame offset."""

    randomize: bool = field(default=False, metadata=dict(boolean=True))
    scale: float = num(1.0, gt=0.0)
    ic_pos: float = num(0.0, ge=0.0, unit="m")
    ic_heading: float = num(0.0, ge=0.0, le=math.pi, unit="rad")
    offset_x: float = num(0.0, unit="m")
    offset_y: float = num(0.0, unit="m")
    tau_authority: float = num(2.0, gt=0.0, unit="N m")
