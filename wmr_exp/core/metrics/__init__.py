"""Per-run metrics (SPEC §6, §6.1) as plain functions on numpy arrays.

Conventions
-----------
* A run has ``N`` control samples ``k = 0 .. N-1`` at times ``t_k = t_0 + k dt``
  (``t`` is always passed as an array).  The *horizon* is ``T = N dt``, i.e. the
  run covers ``[t_0, t_0 + T)``.
* Integrals are rectangle-rule sums exactly as the SPEC writes them,
  ``sum_k f_k dt`` (no trapezoid correction).
* ``W = [t_0 + T_tr, T)`` is the window after the start-up transient
  (``T_tr = metrics.t_transient``, default 5 s): the headline metrics (§6.1) are taken
  on it, because the transient from the shared initial condition makes up almost all of
  the full-horizon IAE and cannot tell controllers apart.
* Every function returns a plain Python ``float``; nothing here does I/O.
  Non-finite data propagate (a diverged run gives ``nan``/``inf`` metrics).
* Time windows ("the last 20 %", "the second half", ``W``) are selected on ``t`` with a
  tiny slack (``1e-9`` of the time span) so that rounding in ``k * dt`` never
  moves a sample in or out of a window.

Units of the adaptive quantities
--------------------------------
The paper's bound ``d_hat = xi_0 + xi_1 ||q|| + xi_2 ||q'||^2`` enters the torque
law (23) next to ``mu_c'``, so ``d_hat`` has the units of an acceleration; the
units below take the linear channel (``m/s^2``, ``||q||`` in m, ``||q'||`` in m/s)
as reference: ``xi_0`` m/s^2, ``xi_1`` 1/s^2, ``xi_2`` 1/m.
(The paper mixes m and rad in ``q`` and ``mu``, and its adaptation law (22) is not
dimensionally homogeneous with (23); these units are nominal.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..fields import num
from . import tracking, torque, sliding, adaptation  # noqa: F401, I001 - their metrics register, in this order
from ._window import check_dt, vec
from .adaptation import ls_slope, xi_drift, xi_rates
from .registry import METRICS, Metric, Signals, metric
from .sliding import s_band_frac, s_max_post
from .torque import (chatter_rms, chattering_hf, chattering_tv, control_effort, highpass, peak_torque, peak_torque_post,
                     switch_rate)
from .tracking import (LOST_FRACTION, conv_time, iae, iae_post, ise, itae, lost_time, onset_response, peak_post,
                       reach_time, rmse, settle_time, ss_err)

__all__ = [
    "METRICS", "Metric", "Signals", "metric", "MetricsConfig",
    "METRIC_NAMES", "METRIC_UNITS", "HEADLINE", "SERIES_KEYS", "LOST_FRACTION",
    "iae", "ise", "itae", "rmse", "settle_time", "conv_time", "reach_time", "ss_err",
    "iae_post", "peak_post", "onset_response", "lost_time",
    "chattering_tv", "chattering_hf", "chatter_rms", "switch_rate", "highpass", "control_effort", "peak_torque",
    "peak_torque_post",
    "s_max_post", "s_band_frac", "ls_slope", "xi_rates", "xi_drift", "run_metrics", "diverged_metrics",
]


@dataclass
class MetricsConfig:
    """Windows and thresholds of the metrics (SPEC §6.1, the ``lost`` status of §6)."""

    t_transient: float = num(5.0, ge=0.0, unit="s")
    onset_window: float = num(5.0, gt=0.0, unit="s")
    hf_cutoff_hz: float = num(50.0, gt=0.0, unit="Hz")
    lost_pos: float = num(0.5, gt=0.0, unit="m")


#: The metrics that separate controllers (SPEC §6.1): the report's headline columns.
HEADLINE: tuple[str, ...] = tuple(m.name for m in METRICS.values() if m.headline)
#: Keys returned by :func:`run_metrics`: the headline set first, then the others, as registered.
METRIC_NAMES: tuple[str, ...] = (*HEADLINE, *(m.name for m in METRICS.values() if not m.headline))
#: SI unit of each metric ("1" = dimensionless fraction).
METRIC_UNITS: dict[str, str] = {m.name: m.unit for m in METRICS.values()}
#: 1-D arrays :func:`run_metrics` expects in ``series``.
SERIES_KEYS: tuple[str, ...] = ("t", "x_e", "y_e", "theta_e", "s_1", "s_2", "tau_1", "tau_2", "xi_0", "xi_1", "xi_2")


def run_metrics(
    series: Mapping[str, np.ndarray],
    dt: float,
    *,
    tol_pos: float = 0.02,
    tol_theta: float = 0.02,
    tol_s: float = 0.01,
    window_fraction: float = 0.2,
    t_transient: float = 5.0,
    onset_window: float = 5.0,
    hf_cutoff_hz: float = 50.0,
    lost_pos: float = 0.5,
    onsets: Sequence[float] = (),
) -> dict[str, float]:
    """All SPEC §6 and §6.1 metrics of one run that did not diverge.

    Parameters
    ----------
    series : Mapping[str, ndarray]
        Equal-length 1-D arrays ``t, x_e, y_e, theta_e, s_1, s_2, tau_1, tau_2,
        xi_0, xi_1, xi_2`` (:data:`SERIES_KEYS`; SI units).  ``s_1, s_2`` may be all
        NaN for a controller without a sliding surface.
    dt : float
        Control period in s; the horizon is ``T = N dt``.
    tol_pos, tol_theta : float, default 0.02
        Tolerances of ``conv_time`` (m, rad); ``tol_pos`` also of ``recovery_time``.
    tol_s : float, default 0.01
        Tolerance on ``||s||`` of ``reach_time`` and on each ``|s_i|`` of ``s_band_frac``.
    window_fraction : float, default 0.2
        Final share of the run used by ``ss_err_pos``.
    t_transient : float, default 5.0
        ``T_tr`` in s: the post-transient window is ``W = [t_0 + T_tr, T)``.
    onset_window : float, default 5.0
        Window of ``onset_peak`` after the onset, in s.
    hf_cutoff_hz : float, default 50.0
        Cut-off of ``chatter_rms`` and ``chattering_hf`` in Hz.
    lost_pos : float, default 0.5
        ``e_pos`` in m beyond which, over the whole final 10 %, the robot is lost; judged
        only when the horizon is longer than ``t_transient``.
    onsets : sequence of float
        Onset times (s) of the disturbance parts; the earliest is used by
        ``onset_peak`` and ``recovery_time`` (``nan`` when empty).

    Returns
    -------
    dict[str, float]
        The keys of :data:`METRIC_NAMES`, in that order; units in :data:`METRIC_UNITS`.
        ``e_pos = sqrt(x_e^2 + y_e^2)``, ``||s|| = sqrt(s_1^2 + s_2^2)``,
        ``tau = (tau_1, tau_2)``.  ``t_diverge`` is the time the robot was lost
        (:func:`lost_time`), ``inf`` while it tracks.
    """
    missing = [k for k in SERIES_KEYS if k not in series]
    if missing:
        raise KeyError(f"series lacks {missing}")
    a = {k: vec(series[k], k) for k in SERIES_KEYS}
    n = a["t"].size
    bad = [k for k, v in a.items() if v.size != n]
    if bad:
        raise ValueError(f"series {bad} differ in length from t ({n})")
    sig = Signals(t=a["t"], dt=check_dt(dt), x_e=a["x_e"], y_e=a["y_e"], theta_e=a["theta_e"], s_1=a["s_1"],
                  s_2=a["s_2"], tau=np.column_stack([a["tau_1"], a["tau_2"]]),
                  xi=np.column_stack([a["xi_0"], a["xi_1"], a["xi_2"]]),
                  t_on=min(onsets) if len(onsets) else math.nan, tol_pos=tol_pos, tol_theta=tol_theta, tol_s=tol_s,
                  window_fraction=window_fraction, t_transient=t_transient, onset_window=onset_window,
                  hf_cutoff_hz=hf_cutoff_hz, lost_pos=lost_pos)
    return {k: float(METRICS[k].fn(sig)) for k in METRIC_NAMES}


def diverged_metrics(t_diverge: float) -> dict[str, float]:
    """The metrics of a run that diverged at ``t_diverge`` (s): NaN but for ``t_diverge``."""
    out = {k: math.nan for k in METRIC_NAMES}
    out["t_diverge"] = float(t_diverge)
    return out
