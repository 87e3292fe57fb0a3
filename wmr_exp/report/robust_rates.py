"""How the adaptive estimates ξ̂ move, measured so that neither a blow-up nor a disturbance onset
decides it (issue 21, point 6).

On the second half of the part of a run that is measured:

* the part ends MARGIN seconds before the run's failure (the divergence criterion's first breach,
  or the onset of a loss), else at the horizon: a slope that takes in the final samples of a
  divergence measures the blow-up (ξ̂ jumping by 10^6 in the last step), not the adaptation;
* the steps within ``(t_on, t_on + onset_window)`` after a disturbance onset are not counted:
  the adaptation answering a step of the disturbance is not a drift.

What is left is summed step by step: ``rise_i`` is the sum of ξ̂_i's increments over the counted
steps, ``rate_i = rise_i / (counted time)``, ``rel_i = |rise_i| / |ξ̂_i(end)|`` (0 when both are
below XI_FLOOR), and ``last_move`` the time of the last counted step that changed any estimate.
"""

from __future__ import annotations

import math

import numpy as np

MARGIN = 0.5      # s before the failure
XI_FLOOR = 1e-9   # an estimate below this counts as 0
MOVE = 1e-12      # a step that changes an estimate by less (relative) does not move it


def measured_end(status: str, t_fail: float, horizon: float, margin: float = MARGIN) -> float:
    if status in ("diverged", "lost") and math.isfinite(t_fail):
        return min(horizon, t_fail - margin)
    return horizon


def xi_motion(t, xi, end: float, onsets=(), onset_window: float = 5.0) -> dict:
    """``t`` (N,), ``xi`` (N, 3): the rise, rate and relative change of each estimate over the second
    half of ``[t_0, end)``, the onset windows left out; ``last_move``; ``window`` = (start, end)."""
    t = np.asarray(t, dtype=float)
    xi = np.asarray(xi, dtype=float)
    if xi.ndim == 1:
        xi = xi[:, None]
    out = {"window": (math.nan, math.nan), "counted": 0.0, "last_move": math.nan,
           "rise": [math.nan] * xi.shape[1], "rate": [math.nan] * xi.shape[1], "rel": [math.nan] * xi.shape[1]}
    if t.size < 3:
        return out
    start = t[0] + 0.5 * (end - t[0])
    sel = (t >= start) & (t < end)
    idx = np.flatnonzero(sel)
    if idx.size < 2:
        return out
    tt, xx = t[idx], xi[idx]
    steps = np.diff(xx, axis=0)
    t0, t1 = tt[:-1], tt[1:]
    keep = np.isfinite(steps).all(axis=1)
    for on in onsets:   # a step that ends at or after the onset and starts within its window follows it
        if on == on and math.isfinite(on):
            keep &= ~((t1 >= on) & (t0 < on + onset_window))
    dt = np.diff(tt)
    counted = float(dt[keep].sum())
    out["window"], out["counted"] = (float(tt[0]), float(end)), counted
    rise = np.where(keep[:, None], steps, 0.0).sum(axis=0)
    final = np.abs(xx[-1])
    moving = keep & (np.abs(steps) > MOVE * np.maximum(np.abs(xx[:-1]), 1.0)).any(axis=1)
    out["last_move"] = float(tt[1:][moving][-1]) if moving.any() else math.nan
    out["rise"] = [float(r) for r in rise]
    out["rate"] = [float(r / counted) if counted > 0 else math.nan for r in rise]
    rel = []
    for r, f in zip(rise, final):
        if abs(f) <= XI_FLOOR:
            rel.append(0.0 if abs(r) <= XI_FLOOR else math.inf)
        else:
            rel.append(float(abs(r) / f))
    out["rel"] = rel
    return out
