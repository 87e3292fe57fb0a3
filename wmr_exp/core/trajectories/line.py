"""Straight-line reference.

Eq. (5) with constant ``v_r`` and ``omega_r = 0``::

    x_r = x0 + v_r t cos theta0,   y_r = y0 + v_r t sin theta0,   theta_r = theta0.

The defaults start at the paper's ``q_r(0) = (1, 2, pi/3)`` with its
``v_r = 2 m/s``.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Reference, Trajectory, as_time_array, constant_twist, require_finite, require_positive


class Line(Trajectory):
    """Straight line at constant speed.

    Parameters
    ----------
    v_r : float
        Reference linear velocity of eq. (5), m/s, > 0.
    x0, y0 : float
        Start position, m.
    theta0 : float
        Constant heading, rad.
    """

    def __init__(self, v_r=2.0, x0=1.0, y0=2.0, theta0=math.pi / 3):
        self.v_r = require_positive("Line", "v_r", v_r)
        self.x0 = require_finite("Line", "x0", x0)
        self.y0 = require_finite("Line", "y0", y0)
        self.theta0 = require_finite("Line", "theta0", theta0)

    def evaluate(self, t: np.ndarray) -> Reference:
        """Evaluate the line at times ``t`` (s); ``omega_r = 0``."""
        return constant_twist(as_time_array(t), self.x0, self.y0, self.theta0, self.v_r, 0.0)
