"""Sinusoidal reference advancing along x.

The curve and its derivatives::

    x = x0 + v_x t            y = y0 + A sin(w t)
    x' = v_x                  y'   =  A w   cos(w t)
    x'' = x''' = 0            y''  = -A w^2 sin(w t)
                              y''' = -A w^3 cos(w t)

feed :func:`~.base.reference_from_planar`, which returns the eq. (5)
reference. Since ``x' = v_x > 0`` the heading stays in ``(-pi/2, pi/2)``,
so the guide is 0 and ``v_r >= v_x > 0``.
"""

from __future__ import annotations

import numpy as np

from .base import Reference, Trajectory, as_time_array, reference_from_planar, require_finite, require_positive


class Sinusoid(Trajectory):
    """Sine wave ``y = y0 + A sin(w t)`` travelled at constant x-speed ``v_x``.

    Parameters
    ----------
    x0, y0 : float
        Position at ``t = 0``, m.
    v_x : float
        Speed along x, m/s, > 0.
    A : float
        Amplitude along y, m (any sign; 0 gives a straight line).
    w : float
        Angular frequency, rad/s.
    """

    def __init__(self, x0=1.0, y0=2.0, v_x=1.5, A=1.0, w=0.5):
        self.x0 = require_finite("Sinusoid", "x0", x0)
        self.y0 = require_finite("Sinusoid", "y0", y0)
        self.v_x = require_positive("Sinusoid", "v_x", v_x)
        self.A = require_finite("Sinusoid", "A", A)
        self.w = require_finite("Sinusoid", "w", w)

    def evaluate(self, t: np.ndarray) -> Reference:
        """Evaluate the sinusoid at times ``t`` (s); see the module docstring."""
        t = as_time_array(t)
        A, w = self.A, self.w
        sin_wt, cos_wt = np.sin(w * t), np.cos(w * t)
        zeros = np.zeros_like(t)
        return reference_from_planar(
            t,
            x=self.x0 + self.v_x * t,
            y=self.y0 + A * sin_wt,
            dx=zeros + self.v_x,
            dy=A * w * cos_wt,
            ddx=zeros,
            ddy=-A * w**2 * sin_wt,
            dddx=zeros,
            dddy=-A * w**3 * cos_wt,
            heading_guide=zeros,
        )
