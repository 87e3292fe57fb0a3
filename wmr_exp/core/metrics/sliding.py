"""Sliding-variable metrics (SPEC §6.1), per channel: ``s_1`` is in m/s, ``s_2`` in rad/s."""

from __future__ import annotations

import math

import numpy as np

from ._window import post_window, same_length, vec
from .registry import Signals, metric


def s_max_post(t, s, t_transient: float) -> float:
    """``max_W |s_i|`` of one channel over ``W = [t_0 + T_tr, T)``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    s : array_like, shape (N,)
        One sliding variable (all NaN for a loop without a surface).
    t_transient : float
        ``T_tr`` in s.

    Returns
    -------
    float
        In the units of ``s``; ``nan`` without a surface or with ``W`` empty.
    """
    t, s = vec(t, "t"), vec(s, "s")
    same_length(t, s.size, "s")
    w = s[post_window(t, t_transient)]
    if not w.size or np.all(np.isnan(s)):
        return math.nan
    return float(np.max(np.abs(w)))


def s_band_frac(t, s_1, s_2, t_transient: float, tol_s: float) -> float:
    """Share of the samples of ``W`` with ``|s_1| <= tol_s`` and ``|s_2| <= tol_s``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    s_1, s_2 : array_like, shape (N,)
        The sliding variables.
    t_transient : float
        ``T_tr`` in s.
    tol_s : float
        Band half-width (``sim.tol_s``).

    Returns
    -------
    float
        In [0, 1]; ``nan`` without a surface (``s`` all NaN) or with ``W`` empty.
    """
    t, s_1, s_2 = vec(t, "t"), vec(s_1, "s_1"), vec(s_2, "s_2")
    same_length(t, s_1.size, "s_1")
    same_length(t, s_2.size, "s_2")
    w = post_window(t, t_transient)
    if not np.any(w) or np.all(np.isnan(s_1)) or np.all(np.isnan(s_2)):
        return math.nan
    inside = (np.abs(s_1[w]) <= tol_s) & (np.abs(s_2[w]) <= tol_s)
    return float(np.mean(inside))


# ------------------------------------------------------------------ registered (SPEC §6, §6.1)
@metric("s1_max_post", unit="m/s", title="max |s₁| after T_tr", help="max |s_1| over W")
def _s1_max_post(s: Signals) -> float:
    return s_max_post(s.t, s.s_1, s.t_transient)


@metric("s2_max_post", unit="rad/s", title="max |s₂| after T_tr", help="max |s_2| over W")
def _s2_max_post(s: Signals) -> float:
    return s_max_post(s.t, s.s_2, s.t_transient)


@metric("s_band_frac", unit="1", title="share in the s band",
        help="share of W with |s_1| <= tol_s and |s_2| <= tol_s")
def _s_band_frac(s: Signals) -> float:
    return s_band_frac(s.t, s.s_1, s.s_2, s.t_transient, s.tol_s)
