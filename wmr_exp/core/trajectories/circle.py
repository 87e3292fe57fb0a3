"""Circular reference of the paper's simulation (Section 4).

Ye & Wang (2020) track constant reference velocities ``v_r = 2 m/s``,
``omega_r = 1 rad/s`` from ``q_r(0) = (1, 2, pi/3)``. Integrating eq. (5)
with constant ``v_r, omega_r`` gives, with ``R = v_r / omega_r``::

    theta_r = theta0 + omega_r t
    x_r     = x0 + R (sin theta_r - sin theta0)
    y_r     = y0 - R (cos theta_r - cos theta0)

a circle of radius ``|R|`` about ``(x0 - R sin theta0, y0 + R cos theta0)``,
counter-clockwise for ``omega_r > 0``. ``omega_r = 0`` is the straight-line
limit ``x_r = x0 + v_r t cos theta0, y_r = y0 + v_r t sin theta0``.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Reference, Trajectory, as_time_array, constant_twist, require_finite, require_positive


class Circle(Trajectory):
    """Constant-velocity circle, the paper's reference.

    Parameters
    ----------
    v_r : float
        Reference linear velocity of eq. (5), m/s, > 0.
    omega_r : float
        Reference angular velocity of eq. (5), rad/s, finite (any sign;
        0 gives a straight line).
    x0, y0 : float
        Reference position at ``t = 0``, m.
    theta0 : float
        Reference heading at ``t = 0``, rad.
    """

    def __init__(self, v_r=2.0, omega_r=1.0, x0=1.0, y0=2.0, theta0=math.pi / 3):
        self.v_r = require_positive("Circle", "v_r", v_r)
        self.omega_r = require_finite("Circle", "omega_r", omega_r)
        self.x0 = require_finite("Circle", "x0", x0)
        self.y0 = require_finite("Circle", "y0", y0)
        self.theta0 = require_finite("Circle", "theta0", theta0)

    @property
    def radius(self) -> float:
        """Radius ``v_r / |omega_r|`` in m (``inf`` for ``omega_r = 0``)."""
        return math.inf if self.omega_r == 0.0 else self.v_r / abs(self.omega_r)

    @property
    def centre(self) -> tuple[float, float]:
        """Centre ``(x0 - R sin theta0, y0 + R cos theta0)``, ``R = v_r / omega_r``."""
        if self.omega_r == 0.0:
            raise ValueError("Circle: omega_r = 0 is a straight line and has no centre")
        r = self.v_r / self.omega_r
        return self.x0 - r * math.sin(self.theta0), self.y0 + r * math.cos(self.theta0)

    def evaluate(self, t: np.ndarray) -> Reference:
        """Evaluate the circle at times ``t`` (s); see the module docstring."""
        return constant_twist(as_time_array(t), self.x0, self.y0, self.theta0, self.v_r, self.omega_r)
