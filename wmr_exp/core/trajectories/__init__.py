"""Reference trajectories ``q_r(t)`` obeying eq. (5) of Ye & Wang (2020).

Each trajectory returns, in closed form, the posture ``(x_r, y_r, theta_r)``,
``v_r, v_r', v_r''`` and ``omega_r, omega_r'`` as a :class:`Reference`.
"""

from .base import Reference, Trajectory
from .circle import Circle
from .csv_waypoints import CsvWaypoints
from .figure_eight import FigureEight
from .line import Line
from .sinusoid import Sinusoid

TRAJECTORIES = {
    "circle": Circle,
    "figure_eight": FigureEight,
    "line": Line,
    "sinusoid": Sinusoid,
    "csv": CsvWaypoints,
}


def make_trajectory(kind: str, **params) -> Trajectory:
    """Build the trajectory registered under ``kind`` with ``params``.

    Parameters
    ----------
    kind : str
        A key of :data:`TRAJECTORIES`.
    **params
        Keyword arguments of that class's constructor.

    Raises
    ------
    ValueError
        If ``kind`` is unknown (the message lists the allowed kinds).
    """
    try:
        cls = TRAJECTORIES[kind]
    except (KeyError, TypeError):
        allowed = ", ".join(sorted(TRAJECTORIES))
        raise ValueError(f"unknown trajectory kind {kind!r}; allowed kinds: {allowed}") from None
    return cls(**params)


__all__ = [
    "Reference",
    "Trajectory",
    "Circle",
    "FigureEight",
    "Line",
    "Sinusoid",
    "CsvWaypoints",
    "TRAJECTORIES",
    "make_trajectory",
]
