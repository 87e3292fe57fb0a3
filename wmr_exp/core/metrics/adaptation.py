"""Metrics of the adaptive estimates xi_hat (SPEC §6.1): how fast they still move at the end.

They are taken on xi_hat itself, not on d_hat = xi_0 + xi_1 ||q|| + xi_2 ||q'||^2, since
||q|| grows with the unwrapped heading even while xi_hat stands still.
"""

from __future__ import annotations

import math

import numpy as np

from ._window import check_dt, second_half, vec
from .registry import Signals, metric


def ls_slope(t, y) -> float:
    """Slope ``b`` of the ordinary least-squares line ``y ~ a + b t``.

    Parameters
    ----------
    t, y : array_like, shape (n,)
        Samples (``n >= 2``).

    Returns
    -------
    float
        In (units of ``y``)/s; ``nan`` for fewer than two samples or non-finite values.
    """
    t, y = vec(t, "t"), vec(y, "y")
    if t.size != y.size:
        raise ValueError(f"t and y differ in length: {t.size} != {y.size}")
    if t.size < 2 or not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        return math.nan
    tc = t - t.mean()
    return float(np.sum(tc * (y - y.mean())) / np.sum(tc * tc))  # not np.dot: BLAS threads cost more than they save


def xi_rates(t, xi, dt: float) -> tuple[float, ...]:
    """Least-squares slope of each estimate over the second half of the horizon
    (``t_k >= t_0 + T/2``, ``T = N dt``): ``xi_0_rate, xi_1_rate, xi_2_rate``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    xi : array_like, shape (N, 3)
        ``xi_0, xi_1, xi_2``.
    dt : float
        Sample period in s.

    Returns
    -------
    tuple of float
        One slope per column, in (units of ``xi_i``)/s.
    """
    t, xi = vec(t, "t"), np.asarray(xi, dtype=float)
    w = second_half(t, check_dt(dt))
    return tuple(ls_slope(t[w], xi[w, j]) for j in range(xi.shape[1]))


def xi_drift(t, xi, dt: float) -> float:
    """``||xi_hat(T) - xi_hat(T/2)|| / (T/2)``: the mean speed of the estimates over the
    second half, in the norm of the 3-vector (SPEC §6.1).

    ``xi_hat(T)`` is the last recorded sample ``k = N-1`` and ``xi_hat(T/2)`` the first
    sample of the second half (``t_k >= t_0 + T/2``); the difference is divided by the
    time between those two samples (``T/2 - dt`` for even ``N``), so that estimates
    moving on a line give exactly the norm of their slopes.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    xi : array_like, shape (N, 3)
        ``xi_0, xi_1, xi_2``.
    dt : float
        Sample period in s.

    Returns
    -------
    float
        In (units of ``xi``)/s (nominal: the components' units differ); ``nan`` when the
        second half holds fewer than two samples.
    """
    t, xi = vec(t, "t"), np.asarray(xi, dtype=float)
    k = int(np.argmax(second_half(t, check_dt(dt))))
    span = float(t[-1] - t[k])
    if span <= 0.0:
        return math.nan
    return float(np.linalg.norm(xi[-1] - xi[k]) / span)


# ------------------------------------------------------------------ registered (SPEC §6, §6.1)
for _i, _unit in enumerate(("m/s²", "1/s²", "1/m")):
    metric(f"xi_{_i}_final", unit=_unit, title=f"ξ̂{_i}(T)", help=f"xi_hat_{_i} at the end of the run")(
        lambda s, i=_i: float(s.xi[-1, i]))


@metric("xi_drift", unit="ξ̂/s", title="ξ̂ drift", help="||xi_hat(T) - xi_hat(T/2)|| / (T/2)")
def _xi_drift(s: Signals) -> float:
    return xi_drift(s.t, s.xi, s.dt)


for _i, _unit in enumerate(("m/s³", "1/s³", "1/(m·s)")):
    metric(f"xi_{_i}_rate", unit=_unit, title=f"ξ̂{_i} rate",
           help=f"least-squares slope of xi_hat_{_i} over the second half")(
        lambda s, i=_i: s.memo("xi_rates", lambda: xi_rates(s.t, s.xi, s.dt))[i])
