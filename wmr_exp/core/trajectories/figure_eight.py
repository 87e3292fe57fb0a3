"""Figure-eight (Lissajous 1:2) reference.

The curve and its derivatives, with ``s = w t``::

    x = x0 + A sin s          y = y0 + (B/2) sin 2s
    x'   =  A w   cos s       y'   =    B w   cos 2s
    x''  = -A w^2 sin s       y''  = -2 B w^2 sin 2s
    x''' = -A w^3 cos s       y''' = -4 B w^3 cos 2s

feed :func:`~.base.reference_from_planar`, which returns the eq. (5)
reference. The speed ``w sqrt(A^2 cos^2 s + B^2 cos^2 2s)`` never vanishes:
``cos s = 0`` forces ``cos 2s = -1``.

Heading: the curvature ``x'y'' - y'x'' = -A B w^3 sin s (2 cos^2 s + 1)``
is zero only at ``s = 0, pi``, so the continuous heading swings between
``atan(B/A)`` and ``-pi - atan(B/A)``, always within less than pi of
``-pi/2``; that constant is the heading guide.

The curve passes through ``(x0, y0)`` at ``t = 0``; the defaults put it at
the paper's ``(x_r(0), y_r(0)) = (1, 2)``.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Reference, Trajectory, as_time_array, reference_from_planar, require_finite, require_positive


class FigureEight(Trajectory):
    """Lissajous figure eight, traversed with ``v_r > 0`` everywhere.

    Parameters
    ----------
    A : float
        Half-width along x, m, > 0.
    B : float
        Height along y (peak-to-peak ``B``), m, > 0.
    w : float
        Angular frequency of the x motion, rad/s, > 0 (period ``2 pi / w``).
    x0, y0 : float
        Crossing point of the eight, reached at ``t = 0``, m.
    """

    def __init__(self, A=3.0, B=3.0, w=0.4, x0=1.0, y0=2.0):
        self.A = require_positive("FigureEight", "A", A)
        self.B = require_positive("FigureEight", "B", B)
        self.w = require_positive("FigureEight", "w", w)
        self.x0 = require_finite("FigureEight", "x0", x0)
        self.y0 = require_finite("FigureEight", "y0", y0)

    def evaluate(self, t: np.ndarray) -> Reference:
        """Evaluate the figure eight at times ``t`` (s); see the module docstring."""
        t = as_time_array(t)
        A, B, w = self.A, self.B, self.w
        s = w * t
        sin_s, cos_s = np.sin(s), np.cos(s)
        sin_2s, cos_2s = np.sin(2.0 * s), np.cos(2.0 * s)
        return reference_from_planar(
            t,
            x=self.x0 + A * sin_s,
            y=self.y0 + 0.5 * B * sin_2s,
            dx=A * w * cos_s,
            dy=B * w * cos_2s,
            ddx=-A * w**2 * sin_s,
            ddy=-2.0 * B * w**2 * sin_2s,
            dddx=-A * w**3 * cos_s,
            dddy=-4.0 * B * w**3 * cos_2s,
            heading_guide=np.full_like(t, -0.5 * math.pi),
        )
