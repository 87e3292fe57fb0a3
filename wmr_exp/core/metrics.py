"""Per-run metrics (SPEC section 6) as plain functions on numpy arrays.

Conventions
-----------
* A run has ``N`` control samples ``k = 0 .. N-1`` at times ``t_k = t_0 + k dt``
  (``t`` is always passed as an array).  The *horizon* is ``T = N dt``, i.e. the
  run covers ``[t_0, t_0 + T)``.
* Integrals are rectangle-rule sums exactly as the SPEC writes them,
  ``sum_k f_k dt`` over all ``N`` samples (no trapezoid correction).
* Every function returns a plain Python ``float``; nothing here does I/O.
  Non-finite data propagate (a diverged run gives ``nan``/``inf`` metrics).
* Time windows ("the last 20 %", "the second half") are selected on ``t`` with a
  tiny slack (``1e-9`` of the time span) so that rounding in ``k * dt`` never
  moves a sample in or out of a window.

Units of the adaptive quantities
--------------------------------
The paper's bound ``d_hat = xi_0 + xi_1 ||q|| + xi_2 ||q'||^2`` enters the torque
law (23) next to ``mu_c'``, so ``d_hat`` has the units of an acceleration; the
units below take the linear channel (``m/s^2``, ``||q||`` in m, ``||q'||`` in m/s)
as reference: ``xi_0`` m/s^2, ``xi_1`` 1/s^2, ``xi_2`` 1/m, ``xi_drift`` m/s^3.
(The paper mixes m and rad in ``q`` and ``mu``, and its adaptation law (22) is not
dimensionally homogeneous with (23); these units are nominal.)
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy import signal

__all__ = [
    "METRIC_NAMES",
    "METRIC_UNITS",
    "SERIES_KEYS",
    "iae",
    "ise",
    "itae",
    "rmse",
    "settle_time",
    "conv_time",
    "reach_time",
    "ss_err",
    "chattering_tv",
    "chattering_hf",
    "energy",
    "peak_torque",
    "drift_rate",
    "run_metrics",
]

#: Keys returned by :func:`run_metrics`, in this order.
METRIC_NAMES: tuple[str, ...] = (
    "iae_x",
    "iae_y",
    "iae_theta",
    "iae_pos",
    "ise_pos",
    "itae_pos",
    "rmse_pos",
    "conv_time",
    "reach_time",
    "ss_err_pos",
    "chattering_tv",
    "chattering_hf",
    "energy",
    "peak_torque",
    "xi_0_final",
    "xi_1_final",
    "xi_2_final",
    "xi_drift",
)

#: SI unit of each metric ("1" = dimensionless fraction).
METRIC_UNITS: dict[str, str] = {
    "iae_x": "m·s",
    "iae_y": "m·s",
    "iae_theta": "rad·s",
    "iae_pos": "m·s",
    "ise_pos": "m²·s",
    "itae_pos": "m·s²",
    "rmse_pos": "m",
    "conv_time": "s",
    "reach_time": "s",
    "ss_err_pos": "m",
    "chattering_tv": "N·m/s",
    "chattering_hf": "1",
    "energy": "N²·m²·s",
    "peak_torque": "N·m",
    "xi_0_final": "m/s²",
    "xi_1_final": "1/s²",
    "xi_2_final": "1/m",
    "xi_drift": "m/s³",
}

#: 1-D arrays :func:`run_metrics` expects in ``series``.
SERIES_KEYS: tuple[str, ...] = (
    "t",
    "x_e",
    "y_e",
    "theta_e",
    "s_1",
    "s_2",
    "tau_1",
    "tau_2",
    "xi_0",
    "xi_1",
    "xi_2",
    "d_hat",
)

_WINDOW_SLACK = 1e-9  # relative to the time span, see module docstring


# --------------------------------------------------------------------------- helpers
def _vec(x, name: str = "array") -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"{name} must not be empty")
    return a


def _torque(tau) -> np.ndarray:
    """Torque as an ``(N, n_channels)`` float array (1-D input = one channel)."""
    a = np.asarray(tau, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] == 0:
        raise ValueError(f"tau must have shape (N, channels), got {np.shape(tau)}")
    return a


def _check_dt(dt: float) -> float:
    dt = float(dt)
    if not dt > 0.0:
        raise ValueError(f"dt must be positive, got {dt}")
    return dt


def _tail_mask(t: np.ndarray, start: float) -> np.ndarray:
    """Boolean mask of the samples with ``t_k >= start`` (up to rounding)."""
    span = float(t[-1] - t[0]) if t.size > 1 else 1.0
    slack = _WINDOW_SLACK * max(abs(span), 1e-300)
    return t >= start - slack


def _second_half(t: np.ndarray, n: int, dt: float) -> np.ndarray:
    """Mask of the second half of the horizon: ``t_k >= t_0 + T/2``, ``T = N dt``."""
    return _tail_mask(t, t[0] + 0.5 * n * dt)


# ------------------------------------------------------------------ error integrals
def iae(e, dt: float) -> float:
    """Integral of the absolute error, rectangle rule.

    ``IAE = sum_k |e_k| dt`` over all samples ``k = 0 .. N-1``.

    Parameters
    ----------
    e : array_like, shape (N,)
        Error samples (e.g. m or rad).
    dt : float
        Sample period in s.

    Returns
    -------
    float
        IAE in (units of ``e``)·s.
    """
    return float(np.sum(np.abs(_vec(e, "e"))) * _check_dt(dt))


def ise(e, dt: float) -> float:
    """Integral of the squared error, rectangle rule.

    ``ISE = sum_k e_k^2 dt``.

    Parameters
    ----------
    e : array_like, shape (N,)
        Error samples.
    dt : float
        Sample period in s.

    Returns
    -------
    float
        ISE in (units of ``e``)²·s.
    """
    e = _vec(e, "e")
    return float(np.sum(e * e) * _check_dt(dt))


def itae(t, e, dt: float) -> float:
    """Integral of time-weighted absolute error, rectangle rule.

    ``ITAE = sum_k t_k |e_k| dt``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    e : array_like, shape (N,)
        Error samples.
    dt : float
        Sample period in s.

    Returns
    -------
    float
        ITAE in (units of ``e``)·s².
    """
    t, e = _vec(t, "t"), _vec(e, "e")
    if t.shape != e.shape:
        raise ValueError(f"t and e differ in length: {t.size} != {e.size}")
    return float(np.sum(t * np.abs(e)) * _check_dt(dt))


def rmse(e) -> float:
    """Root mean square of the error over all samples.

    ``RMSE = sqrt( (1/N) sum_k e_k^2 )``.

    Parameters
    ----------
    e : array_like, shape (N,)
        Error samples.

    Returns
    -------
    float
        RMSE in the units of ``e``.
    """
    e = _vec(e, "e")
    return float(np.sqrt(np.mean(e * e)))


# ------------------------------------------------------------------- settling times
def settle_time(t, ok) -> float:
    """First time from which a condition holds up to the end of the run.

    Returns ``t_k`` for the smallest ``k`` such that ``ok[j]`` is True for
    every ``j >= k``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    ok : array_like of bool, shape (N,)
        The condition at each sample.

    Returns
    -------
    float
        Settling time in s: ``t[0]`` if ``ok`` is always True, ``inf`` if
        ``ok[-1]`` is False (the run never settles).
    """
    t = _vec(t, "t")
    ok = np.asarray(ok, dtype=bool)
    if ok.shape != t.shape:
        raise ValueError(f"t and ok differ in shape: {t.shape} != {ok.shape}")
    if not ok[-1]:
        return float("inf")
    bad = np.flatnonzero(~ok)
    k = 0 if bad.size == 0 else int(bad[-1]) + 1
    return float(t[k])


def conv_time(t, e_pos, theta_e, tol_pos: float = 0.02, tol_theta: float = 0.02) -> float:
    """Convergence time of the tracking error.

    First ``t`` from which ``e_pos <= tol_pos`` and ``|theta_e| <= tol_theta``
    both hold to the end (see :func:`settle_time`); ``inf`` if never.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    e_pos : array_like, shape (N,)
        Position error ``sqrt(x_e^2 + y_e^2)`` in m.
    theta_e : array_like, shape (N,)
        Heading error in rad (wrapped).
    tol_pos : float, default 0.02
        Position tolerance in m.
    tol_theta : float, default 0.02
        Heading tolerance in rad.

    Returns
    -------
    float
        Convergence time in s (``inf`` if not converged). NaN samples count as
        not converged.
    """
    e_pos, theta_e = _vec(e_pos, "e_pos"), _vec(theta_e, "theta_e")
    ok = (e_pos <= tol_pos) & (np.abs(theta_e) <= tol_theta)
    return settle_time(t, ok)


def reach_time(t, s_norm, tol: float = 0.01) -> float:
    """Reaching time of the sliding surface.

    First ``t`` from which ``||s|| <= tol`` holds to the end (see
    :func:`settle_time`).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    s_norm : array_like, shape (N,)
        Euclidean norm of the sliding variable, ``||s||``.
    tol : float, default 0.01
        Tolerance on ``||s||`` (units of ``s``).

    Returns
    -------
    float
        Reaching time in s; ``inf`` if never reached; ``nan`` if ``s_norm`` is
        all NaN (the controller has no sliding surface).
    """
    s_norm = _vec(s_norm, "s_norm")
    if np.all(np.isnan(s_norm)):
        return float("nan")
    return settle_time(t, s_norm <= tol)


# ----------------------------------------------------------------- steady state
def ss_err(t, e, horizon: float, fraction: float = 0.2) -> float:
    """Steady-state error: RMS of ``e`` over the last part of the horizon.

    The run covers ``[t_0, t_0 + horizon)`` (``horizon = N dt``); the window is
    its last ``fraction``, i.e. the samples with
    ``t_k >= t_0 + (1 - fraction) * horizon``.  With ``N = 20000``,
    ``dt = 1 ms`` and ``fraction = 0.2`` that is samples 16000 .. 19999.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    e : array_like, shape (N,)
        Error samples.
    horizon : float
        Horizon ``T`` in s (``N dt``).
    fraction : float, default 0.2
        Share of the horizon, at its end, that forms the window (0 < fraction <= 1).

    Returns
    -------
    float
        ``sqrt(mean(e_k^2))`` over the window, in the units of ``e``; ``nan``
        if the window holds no sample.
    """
    t, e = _vec(t, "t"), _vec(e, "e")
    if t.shape != e.shape:
        raise ValueError(f"t and e differ in length: {t.size} != {e.size}")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    w = _tail_mask(t, t[0] + (1.0 - fraction) * float(horizon))
    if not np.any(w):
        return float("nan")
    return rmse(e[w])


# ------------------------------------------------------------------- chattering
def chattering_tv(t, tau, dt: float) -> float:
    """Total variation of the torque per second over the second half of the run.

    With ``T = N dt`` the window is the samples with ``t_k >= t_0 + T/2`` (the
    settled part), ``k = k0 .. N-1``, and

    ``TV = sum_{k=k0}^{N-2} ||tau_{k+1} - tau_k||_1 / ((N - 1 - k0) dt)``.

    The SPEC writes the divisor as ``/T``; it is read here as the duration of the
    window the sum runs over (number of differences times ``dt``), so that the
    result is, as the SPEC's words say, a variation *per second*.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    tau : array_like, shape (N, 2)
        Wheel torques in N·m (any number of channels; 1-D = one channel).
    dt : float
        Sample period in s.

    Returns
    -------
    float
        Total variation per second in N·m/s; ``nan`` if the window has fewer
        than two samples.
    """
    t, tau, dt = _vec(t, "t"), _torque(tau), _check_dt(dt)
    if tau.shape[0] != t.size:
        raise ValueError(f"t and tau differ in length: {t.size} != {tau.shape[0]}")
    w = tau[_second_half(t, t.size, dt)]
    n_diff = w.shape[0] - 1
    if n_diff < 1:
        return float("nan")
    return float(np.sum(np.abs(np.diff(w, axis=0))) / (n_diff * dt))


def chattering_hf(t, tau, dt: float, f_cut: float = 50.0) -> float:
    """Share of the torque's power above ``f_cut`` over the second half of the run.

    Window as in :func:`chattering_tv`.  Each channel has its window mean
    removed and its one-sided periodogram ``P_c(f)`` taken (boxcar window, so
    the split is the exact Parseval split of the window's DFT); then

    ``HF = sum_c sum_{f > f_cut} P_c(f) / sum_c sum_{f > 0} P_c(f)``

    (channels summed, DC excluded).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    tau : array_like, shape (N, 2)
        Wheel torques in N·m (any number of channels; 1-D = one channel).
    dt : float
        Sample period in s (sampling rate ``1/dt`` Hz).
    f_cut : float, default 50.0
        Cut-off frequency in Hz.

    Returns
    -------
    float
        Fraction in [0, 1] (dimensionless).  ``0.0`` for a signal constant over
        the window (no power), ``nan`` if the window has fewer than two samples
        or holds non-finite values.
    """
    t, tau, dt = _vec(t, "t"), _torque(tau), _check_dt(dt)
    if tau.shape[0] != t.size:
        raise ValueError(f"t and tau differ in length: {t.size} != {tau.shape[0]}")
    w = tau[_second_half(t, t.size, dt)]
    if w.shape[0] < 2 or not np.all(np.isfinite(w)):
        return float("nan")
    x = w - w.mean(axis=0)
    scale = max(1.0, float(np.max(np.abs(w))))
    if float(np.max(np.abs(x))) <= 1e-12 * scale:
        return 0.0
    f, p = signal.periodogram(x, fs=1.0 / dt, window="boxcar", detrend=False, axis=0)
    total = float(np.sum(p[f > 0.0]))
    if total <= 0.0:
        return 0.0
    return float(np.sum(p[f > f_cut]) / total)


# ----------------------------------------------------------------------- effort
def energy(tau, dt: float) -> float:
    """Control effort ``sum_k ||tau_k||_2^2 dt`` over all samples.

    Parameters
    ----------
    tau : array_like, shape (N, 2)
        Wheel torques in N·m (1-D = one channel).
    dt : float
        Sample period in s.

    Returns
    -------
    float
        Effort in N²·m²·s.
    """
    tau = _torque(tau)
    return float(np.sum(tau * tau) * _check_dt(dt))


def peak_torque(tau) -> float:
    """Largest absolute torque over all samples and channels, ``max |tau_i|``.

    Parameters
    ----------
    tau : array_like, shape (N, 2)
        Wheel torques in N·m.

    Returns
    -------
    float
        Peak torque in N·m (``nan`` if any sample is NaN).
    """
    return float(np.max(np.abs(_torque(tau))))


# ------------------------------------------------------------------ adaptation
def drift_rate(t, y, fraction: float = 0.2) -> float:
    """Least-squares slope of ``y`` over the last part of the run.

    The window is the last ``fraction`` of the samples' time span
    ``[t_0, t_{N-1}]``: samples with ``t_k >= t_0 + (1 - fraction)(t_{N-1} - t_0)``.
    The slope is that of the ordinary least-squares line ``y ~ a + b t``
    on the window.  Used as ``xi_drift`` on ``d_hat``: plain adaptation under
    noise keeps growing (``b > 0``), dead-zone adaptation settles (``b ~ 0``).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    y : array_like, shape (N,)
        Signal (e.g. ``d_hat``).
    fraction : float, default 0.2
        Share of the time span, at its end, that forms the window (0 < fraction <= 1).

    Returns
    -------
    float
        Slope ``b`` in (units of ``y``)/s; ``nan`` if the window has fewer
        than two samples or holds non-finite values.
    """
    t, y = _vec(t, "t"), _vec(y, "y")
    if t.shape != y.shape:
        raise ValueError(f"t and y differ in length: {t.size} != {y.size}")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    w = _tail_mask(t, t[0] + (1.0 - fraction) * float(t[-1] - t[0]))
    tw, yw = t[w], y[w]
    if tw.size < 2 or not (np.all(np.isfinite(tw)) and np.all(np.isfinite(yw))):
        return float("nan")
    tc = tw - tw.mean()
    return float(np.dot(tc, yw - yw.mean()) / np.dot(tc, tc))


# ---------------------------------------------------------------------- per run
def run_metrics(
    series: Mapping[str, np.ndarray],
    dt: float,
    *,
    tol_pos: float = 0.02,
    tol_theta: float = 0.02,
    tol_s: float = 0.01,
    window_fraction: float = 0.2,
    f_cut: float = 50.0,
) -> dict[str, float]:
    """All SPEC section 6 metrics of one run.

    Parameters
    ----------
    series : Mapping[str, ndarray]
        Equal-length 1-D arrays ``t, x_e, y_e, theta_e, s_1, s_2, tau_1, tau_2,
        xi_0, xi_1, xi_2, d_hat`` (:data:`SERIES_KEYS`; SI units).  ``s_1, s_2``
        may be all NaN for a controller without a sliding surface.
    dt : float
        Control period in s; the horizon is ``T = N dt``.
    tol_pos : float, default 0.02
        Position tolerance of ``conv_time`` in m.
    tol_theta : float, default 0.02
        Heading tolerance of ``conv_time`` in rad.
    tol_s : float, default 0.01
        Tolerance on ``||s||`` of ``reach_time``.
    window_fraction : float, default 0.2
        Final share of the run used by ``ss_err_pos`` and ``xi_drift``.
    f_cut : float, default 50.0
        Cut-off frequency of ``chattering_hf`` in Hz.

    Returns
    -------
    dict[str, float]
        The keys of :data:`METRIC_NAMES`, in that order; units in
        :data:`METRIC_UNITS`.  ``e_pos = sqrt(x_e^2 + y_e^2)``,
        ``||s|| = sqrt(s_1^2 + s_2^2)``, ``tau = (tau_1, tau_2)``.
    """
    missing = [k for k in SERIES_KEYS if k not in series]
    if missing:
        raise KeyError(f"series lacks {missing}")
    a = {k: _vec(series[k], k) for k in SERIES_KEYS}
    n = a["t"].size
    bad = [k for k, v in a.items() if v.size != n]
    if bad:
        raise ValueError(f"series {bad} differ in length from t ({n})")
    dt = _check_dt(dt)
    t = a["t"]
    e_pos = np.hypot(a["x_e"], a["y_e"])
    s_norm = np.hypot(a["s_1"], a["s_2"])
    tau = np.column_stack([a["tau_1"], a["tau_2"]])

    out = {
        "iae_x": iae(a["x_e"], dt),
        "iae_y": iae(a["y_e"], dt),
        "iae_theta": iae(a["theta_e"], dt),
        "iae_pos": iae(e_pos, dt),
        "ise_pos": ise(e_pos, dt),
        "itae_pos": itae(t, e_pos, dt),
        "rmse_pos": rmse(e_pos),
        "conv_time": conv_time(t, e_pos, a["theta_e"], tol_pos, tol_theta),
        "reach_time": reach_time(t, s_norm, tol_s),
        "ss_err_pos": ss_err(t, e_pos, n * dt, window_fraction),
        "chattering_tv": chattering_tv(t, tau, dt),
        "chattering_hf": chattering_hf(t, tau, dt, f_cut),
        "energy": energy(tau, dt),
        "peak_torque": peak_torque(tau),
        "xi_0_final": float(a["xi_0"][-1]),
        "xi_1_final": float(a["xi_1"][-1]),
        "xi_2_final": float(a["xi_2"][-1]),
        "xi_drift": drift_rate(t, a["d_hat"], window_fraction),
    }
    return {k: float(out[k]) for k in METRIC_NAMES}
