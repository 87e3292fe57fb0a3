"""Tracking while both run (SPEC §6.3): paired comparisons on the window in which both runs of a
pair still track, so that "X fails less often" and "X tracks better while both run" are two
statements, each with its own n.

For the runs of two controllers on the same scenario and seed the window is
``W' = [T_tr, t_end)`` with ``t_end = min(T, t_fail,X - MARGIN, t_fail,Y - MARGIN)``: it stops
MARGIN seconds before the earlier failure (divergence, or the onset of a loss), so the blow-up
itself is not measured. A pair whose window is shorter than MIN_WINDOW is not compared. On
``W'`` (N' samples), from each run's own series:

* ``e_mean``: the mean position error, ``sum_W' e_pos dt / |W'|`` (m) — ``iae_pos_post`` per
  second of window, so that windows of different lengths compare;
* ``e_peak``: ``max_W' e_pos`` (m);
* ``chatter_rms``: the RMS over ``W'`` of the torque above ``metrics.hf_cutoff_hz`` (N·m), the
  high-pass (:func:`wmr_exp.core.metrics.highpass`) applied once to the run's own usable part
  ``[T_tr, own end)``;
* ``effort_rate``: ``sum_W' ||tau||^2 dt / |W'|`` (N²·m²).

When neither run fails, ``W'`` is the headline window ``W = [T_tr, T)``. Every run's series is
read once (:mod:`.series_pass`); each metric is evaluated for all the window ends the run needs
from cumulative sums, not recomputed per window.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

MARGIN = 0.5          # s: the window ends this long before the earlier failure
MIN_WINDOW = 1.0      # s: shorter windows are not compared
WINDOW_METRICS = ("e_mean", "e_peak", "chatter_rms", "effort_rate")
WINDOW_UNITS = {"e_mean": "m", "e_peak": "m", "chatter_rms": "N·m", "effort_rate": "N²·m²"}
WINDOW_TITLES = {"e_mean": "mean error", "e_peak": "peak error", "chatter_rms": "chatter RMS",
                 "effort_rate": "effort per s"}
#: the full-horizon metric each windowed one stands beside
FULL_OF = {"e_mean": "iae_pos_post", "e_peak": "peak_err_post", "chatter_rms": "chatter_rms",
           "effort_rate": "control_effort"}


def own_end(status: str, t_fail: float, horizon: float, margin: float = MARGIN) -> float:
    """Where a run's usable part ends: MARGIN before its failure, else its horizon."""
    if status in ("diverged", "lost") and math.isfinite(t_fail):
        return min(horizon, t_fail - margin)
    return horizon


def window_values(t, e_pos, tau, t_tr: float, ends, end_own: float, dt: float, f_cut: float) -> np.ndarray:
    """The WINDOW_METRICS of one run on ``[t_tr, end)`` for each of ``ends`` (each <= ``end_own``).

    Returns an array (len(ends), 4); a row is NaN where the window holds fewer than 2 samples
    or a non-finite value.
    """
    from ..core.metrics import highpass

    t = np.asarray(t, dtype=float)
    ends = np.asarray(ends, dtype=float)
    out = np.full((ends.size, len(WINDOW_METRICS)), np.nan)
    slack = 1e-9 * max(1.0, abs(float(t[-1] - t[0]))) if t.size > 1 else 1e-9
    k0 = int(np.searchsorted(t, t_tr - slack, side="left"))
    k_own = int(np.searchsorted(t, end_own - slack, side="left"))   # samples t_k < end_own
    if k_own - k0 < 2:
        return out
    e = np.asarray(e_pos, dtype=float)[k0:k_own]
    tq = np.asarray(tau, dtype=float)[k0:k_own]
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(tq))):
        good = np.isfinite(e) & np.all(np.isfinite(tq), axis=1)
        k_own = k0 + int(np.argmin(good)) if not good.all() else k_own   # stop at the first bad sample
        e, tq = e[:k_own - k0], tq[:k_own - k0]
        if e.size < 2:
            return out
    zero = np.zeros(1)
    cum_e = np.concatenate([zero, np.cumsum(e)])
    run_max = np.maximum.accumulate(e)
    cum_u = np.concatenate([zero, np.cumsum(np.sum(tq ** 2, axis=1))])
    try:
        hp = highpass(tq, dt, f_cut)
        cum_h = np.concatenate([zero, np.cumsum(np.sum(hp ** 2, axis=1))])
    except ValueError:   # too short for the filter's padding, or f_cut above Nyquist
        cum_h = None
    kk = np.searchsorted(t[k0:k0 + e.size], ends - slack, side="left")   # samples in the window
    for i, n in enumerate(kk):
        if n < 2:
            continue
        out[i, 0] = cum_e[n] / n
        out[i, 1] = run_max[n - 1]
        out[i, 2] = math.sqrt(cum_h[n] / n) if cum_h is not None else math.nan
        out[i, 3] = cum_u[n] / n
    return out


def pair_ends(df: pd.DataFrame, horizon: dict[str, float], t_tr: float, margin: float = MARGIN,
              min_window: float = MIN_WINDOW) -> pd.DataFrame:
    """Every pair of runs of two controllers on one scenario and seed, with its window end.

    ``df``: one row a run (run_dir, scenario, seed, controller_label, status, t_fail). Returns
    one row a pair: scenario, seed, a, b (controllers), run_a, run_b, end (NaN: the window is
    shorter than ``min_window``)."""
    d = df[df["status"] != "failed"].copy()
    d["h"] = d["scenario"].map(horizon).astype(float)
    d["own"] = [own_end(s, float(tf), float(h), margin) for s, tf, h in zip(d["status"], d["t_fail"], d["h"])]
    d = d[["scenario", "seed", "controller_label", "run_dir", "own"]]
    m = d.merge(d, on=["scenario", "seed"], suffixes=("_a", "_b"))
    m = m[m["controller_label_a"] != m["controller_label_b"]]
    end = np.minimum(m["own_a"].to_numpy(float), m["own_b"].to_numpy(float))
    m["end"] = np.where(end - t_tr >= min_window, end, np.nan)
    return m.rename(columns={"controller_label_a": "a", "controller_label_b": "b", "run_dir_a": "run_a",
                             "run_dir_b": "run_b"})[["scenario", "seed", "a", "b", "run_a", "run_b", "end",
                                                      "own_a", "own_b"]].reset_index(drop=True)


def requests(pairs: pd.DataFrame) -> dict[str, tuple[float, list[float]]]:
    """run_dir -> (its own end, the window ends it is needed at)."""
    out: dict[str, tuple[float, set]] = {}
    for run, own, end in zip(pairs["run_a"], pairs["own_a"], pairs["end"]):
        if end == end:
            out.setdefault(run, (own, set()))[1].add(float(end))
    return {k: (own, sorted(ends)) for k, (own, ends) in out.items()}


def lookup(values: dict[str, dict[float, np.ndarray]], pairs: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Per pair: the metric of run a and of run b on their common window (NaN where not computed)."""
    j = WINDOW_METRICS.index(metric)

    def get(run, end):
        v = values.get(run, {}).get(float(end)) if end == end else None
        return float(v[j]) if v is not None else math.nan

    out = pairs[["scenario", "seed", "a", "b", "end"]].copy()
    out["x_a"] = [get(r, e) for r, e in zip(pairs["run_a"], pairs["end"])]
    out["x_b"] = [get(r, e) for r, e in zip(pairs["run_b"], pairs["end"])]
    return out
