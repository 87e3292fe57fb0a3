"""Reference container, trajectory base class and shared closed-form helpers.

A reference trajectory of Ye & Wang (2020) is a posture ``q_r = (x_r, y_r,
theta_r)`` driven by the reference velocities ``mu_r = (v_r, omega_r)``
through the unicycle kinematics, eq. (5)::

    x_r' = v_r cos(theta_r),   y_r' = v_r sin(theta_r),   theta_r' = omega_r.

The controller also needs ``v_r'``, ``omega_r'`` (Assumption 1, the kinematic
controller (15) and its derivative used in (16)-(23)) and ``v_r''``; every
trajectory here returns them in closed form.

For a curve given as ``x(t), y(t)`` the reference follows from the planar
derivatives (see :func:`reference_from_planar`)::

    v_r      = hypot(x', y')
    theta_r  = atan2(y', x')                      (made continuous in t)
    omega_r  = (x' y'' - y' x'') / v_r^2
    v_r'     = P / v_r,                 P = x' x'' + y' y''
    v_r''    = (P' - v_r'^2) / v_r,     P' = x''^2 + y''^2 + x' x''' + y' y'''
    omega_r' = (C' - 2 omega_r P) / v_r^2,        C' = x' y''' - y' x'''

(``v_r''`` follows from differentiating ``v_r v_r' = P``; ``omega_r'`` from
differentiating ``omega_r v_r^2 = C`` with ``C = x' y'' - y' x''``.) Third
derivatives of ``x, y`` are therefore the highest ones needed.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Reference:
    """Reference posture, velocities and their derivatives at sample times.

    All fields are numpy arrays of the shape of ``t`` (SI units: s, m, rad,
    m/s, m/s^2, m/s^3, rad/s, rad/s^2).

    Attributes
    ----------
    t : ndarray
        Sample times.
    x_r, y_r, theta_r : ndarray
        Reference posture ``q_r`` of eq. (5); ``theta_r`` is continuous in
        time (no 2*pi jumps), it is not wrapped to (-pi, pi].
    v_r, dv_r, ddv_r : ndarray
        Reference linear velocity of eq. (5) and its first and second time
        derivatives.
    omega_r, domega_r : ndarray
        Reference angular velocity of eq. (5) and its time derivative.
    """

    t: np.ndarray
    x_r: np.ndarray
    y_r: np.ndarray
    theta_r: np.ndarray
    v_r: np.ndarray
    dv_r: np.ndarray
    ddv_r: np.ndarray
    omega_r: np.ndarray
    domega_r: np.ndarray

    @property
    def q_r(self) -> np.ndarray:
        """Posture stacked on the last axis, shape ``t.shape + (3,)``."""
        return np.stack([self.x_r, self.y_r, self.theta_r], axis=-1)

    @property
    def mu_r(self) -> np.ndarray:
        """Velocities ``(v_r, omega_r)`` stacked on the last axis."""
        return np.stack([self.v_r, self.omega_r], axis=-1)


class Trajectory(abc.ABC):
    """A reference trajectory obeying eq. (5), evaluated in closed form."""

    @abc.abstractmethod
    def evaluate(self, t: np.ndarray) -> Reference:
        """Evaluate the reference at times ``t``.

        Parameters
        ----------
        t : array_like
            Sample times in s, any shape (a scalar gives 0-d arrays). The
            result at a time does not depend on the other samples.

        Returns
        -------
        Reference
            Posture, velocities and derivatives at ``t``.
        """


def as_time_array(t) -> np.ndarray:
    """Return ``t`` as a float array, rejecting non-finite times."""
    t = np.asarray(t, dtype=float)
    if not np.all(np.isfinite(t)):
        raise ValueError("t must contain only finite times (s)")
    return t


def require_finite(owner: str, name: str, value) -> float:
    """Return ``value`` as a float, or raise if it is not a finite number."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}: {name} must be a finite number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{owner}: {name} must be a finite number, got {value!r}")
    return number


def require_positive(owner: str, name: str, value) -> float:
    """Return ``value`` as a float, or raise if it is not finite and > 0."""
    number = require_finite(owner, name, value)
    if number <= 0.0:
        raise ValueError(f"{owner}: {name} must be a finite number > 0, got {value!r}")
    return number


def constant_twist(t, x0, y0, theta0, v, omega) -> Reference:
    """Closed-form solution of eq. (5) for constant ``v_r`` and ``omega_r``.

    ``theta_r = theta0 + omega t`` and, with ``R = v / omega``::

        x_r = x0 + R (sin theta_r - sin theta0)
        y_r = y0 - R (cos theta_r - cos theta0)

    written as ``x_r = x0 + v t cos(theta0 + omega t / 2) sinc(omega t / 2)``
    (and likewise for ``y_r``), which is exact, stable for small ``omega`` and
    gives the straight line ``x0 + v t cos(theta0)`` at ``omega = 0``.

    Parameters
    ----------
    t : ndarray
        Time since the initial posture, s (may be negative).
    x0, y0, theta0 : float
        Posture at ``t = 0``.
    v, omega : float
        Constant linear (m/s) and angular (rad/s) reference velocities.

    Returns
    -------
    Reference
        With ``dv_r = ddv_r = domega_r = 0``.
    """
    half_turn = 0.5 * omega * t
    chord = v * t * np.sinc(half_turn / np.pi)  # np.sinc(u) = sin(pi u) / (pi u)
    mid_heading = theta0 + half_turn
    zeros = np.zeros_like(t)
    return Reference(
        t=t,
        x_r=x0 + chord * np.cos(mid_heading),
        y_r=y0 + chord * np.sin(mid_heading),
        theta_r=theta0 + omega * t,
        v_r=zeros + v,
        dv_r=zeros,
        ddv_r=zeros.copy(),
        omega_r=zeros + omega,
        domega_r=zeros.copy(),
    )


def reference_from_planar(t, x, y, dx, dy, ddx, ddy, dddx, dddy, heading_guide) -> Reference:
    """Build the eq. (5) reference of a planar curve from its derivatives.

    Parameters
    ----------
    t : ndarray
        Sample times, s.
    x, y : ndarray
        Position of the curve, m.
    dx, dy, ddx, ddy, dddx, dddy : ndarray
        First, second and third time derivatives of ``x`` and ``y``.
    heading_guide : ndarray
        A continuous angle ``phi(t)`` (rad) known to stay within less than
        pi of the true heading. The heading is measured from it::

            theta_r = phi + atan2(-sin(phi) x' + cos(phi) y',
                                   cos(phi) x' + sin(phi) y')

        so ``theta_r`` is a continuous function of ``t`` alone (no
        ``np.unwrap``, hence independent of the other samples).

    Returns
    -------
    Reference
        ``v_r, theta_r, omega_r`` and ``v_r', v_r'', omega_r'`` by the chain
        rule (formulas in the module docstring).

    Raises
    ------
    ValueError
        If the speed ``hypot(x', y')`` vanishes, where the heading of eq. (5)
        is undefined.
    """
    v = np.hypot(dx, dy)
    if np.any(v <= 0.0):
        raise ValueError("reference speed hypot(x', y') must be > 0 (heading undefined)")
    cos_phi, sin_phi = np.cos(heading_guide), np.sin(heading_guide)
    theta = heading_guide + np.arctan2(-sin_phi * dx + cos_phi * dy, cos_phi * dx + sin_phi * dy)

    p = dx * ddx + dy * ddy  # = v v'
    dp = ddx**2 + ddy**2 + dx * dddx + dy * dddy
    c = dx * ddy - dy * ddx  # = omega v^2
    dc = dx * dddy - dy * dddx

    dv = p / v
    omega = c / v**2
    return Reference(
        t=t,
        x_r=x,
        y_r=y,
        theta_r=theta,
        v_r=v,
        dv_r=dv,
        ddv_r=(dp - dv**2) / v,
        omega_r=omega,
        domega_r=(dc - 2.0 * omega * p) / v**2,
    )
