"""Tracking-error metrics (SPEC §6 and §6.1): error integrals, settling, steady state,
the post-transient window, the response to a disturbance onset, and loss of tracking."""

from __future__ import annotations

import math

import numpy as np

from ._window import check_dt, post_window, same_length, tail_mask, until_mask, vec
from .registry import Signals, metric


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
    return float(np.sum(np.abs(vec(e, "e"))) * check_dt(dt))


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
    e = vec(e, "e")
    return float(np.sum(e * e) * check_dt(dt))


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
    t, e = vec(t, "t"), vec(e, "e")
    if t.shape != e.shape:
        raise ValueError(f"t and e differ in length: {t.size} != {e.size}")
    return float(np.sum(t * np.abs(e)) * check_dt(dt))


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
    e = vec(e, "e")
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
    t = vec(t, "t")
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
    e_pos, theta_e = vec(e_pos, "e_pos"), vec(theta_e, "theta_e")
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
    s_norm = vec(s_norm, "s_norm")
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
    t, e = vec(t, "t"), vec(e, "e")
    if t.shape != e.shape:
        raise ValueError(f"t and e differ in length: {t.size} != {e.size}")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must be in (0, 1], got {fraction}")
    w = tail_mask(t, t[0] + (1.0 - fraction) * float(horizon))
    if not np.any(w):
        return float("nan")
    return rmse(e[w])



# ------------------------------------------------------- after the transient (§6.1)
def iae_post(t, e, dt: float, t_transient: float) -> float:
    """IAE over the window after the start-up transient.

    ``sum_{t_k in W} |e_k| dt`` with ``W = [t_0 + T_tr, T)``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    e : array_like, shape (N,)
        Error samples (``e_pos`` for ``iae_pos_post``).
    dt : float
        Sample period in s.
    t_transient : float
        ``T_tr`` in s (``metrics.t_transient``).

    Returns
    -------
    float
        In (units of ``e``)·s; ``nan`` if ``W`` holds no sample.
    """
    t, e = vec(t, "t"), vec(e, "e")
    same_length(t, e.size, "e")
    w = post_window(t, t_transient)
    if not np.any(w):
        return math.nan
    return float(np.sum(np.abs(e[w])) * check_dt(dt))


def peak_post(t, e, t_transient: float) -> float:
    """Largest ``|e|`` over the window after the transient, ``max_W |e_k|``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    e : array_like, shape (N,)
        Error samples.
    t_transient : float
        ``T_tr`` in s.

    Returns
    -------
    float
        In the units of ``e``; ``nan`` if ``W`` is empty.
    """
    t, e = vec(t, "t"), vec(e, "e")
    same_length(t, e.size, "e")
    w = post_window(t, t_transient)
    if not np.any(w):
        return math.nan
    return float(np.max(np.abs(e[w])))


def onset_response(t, e_pos, t_on, window: float, tol_pos: float) -> tuple[float, float]:
    """Peak and recovery of the error after a disturbance onset at ``t_on``.

    With ``k_on`` the first sample at or after ``t_on``:
    ``onset_peak = max e_pos`` over ``[t_on, t_on + window]`` minus ``e_pos[k_on]``;
    ``recovery_time = settle_time(t[k_on:], e_pos <= tol_pos) - t_on``, the first
    ``t - t_on`` from which ``e_pos <= tol_pos`` holds to the end (``inf`` if never).

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    e_pos : array_like, shape (N,)
        Position error in m.
    t_on : float or None
        Onset time in s; ``None``/``nan`` for no onset.
    window : float
        ``metrics.onset_window`` in s.
    tol_pos : float
        Position tolerance in m (``sim.tol_pos``).

    Returns
    -------
    (float, float)
        ``(onset_peak in m, recovery_time in s)``; both ``nan`` without an onset or
        when ``t_on`` is after the last sample.
    """
    t, e_pos = vec(t, "t"), vec(e_pos, "e_pos")
    same_length(t, e_pos.size, "e_pos")
    if t_on is None or not math.isfinite(float(t_on)):
        return math.nan, math.nan
    t_on = float(t_on)
    after = tail_mask(t, t_on)
    if not np.any(after):
        return math.nan, math.nan
    k_on = int(np.argmax(after))
    seg = e_pos[k_on:]
    in_win = until_mask(t[k_on:], t_on + float(window))
    peak = float(np.max(seg[in_win]) - seg[0])
    recovery = settle_time(t[k_on:], seg <= tol_pos) - t_on
    return peak, float(max(recovery, 0.0))


def lost_time(t, e_pos, horizon: float, lost_pos: float, fraction: float = 0.1) -> float:
    """When the robot was lost: ``inf`` unless ``e_pos > lost_pos`` on every sample of the
    last ``fraction`` of the horizon (SPEC §6, status ``lost``); then the first ``t`` from
    which ``e_pos > lost_pos`` holds to the end.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    e_pos : array_like, shape (N,)
        Position error in m.
    horizon : float
        ``T = N dt`` in s.
    lost_pos : float
        ``metrics.lost_pos`` in m.
    fraction : float, default 0.1
        Final share of the horizon that must lie beyond ``lost_pos``.

    Returns
    -------
    float
        Time in s, ``inf`` when the run still tracks.
    """
    t, e_pos = vec(t, "t"), vec(e_pos, "e_pos")
    same_length(t, e_pos.size, "e_pos")
    w = tail_mask(t, t[0] + (1.0 - fraction) * float(horizon))
    if not np.any(w) or not np.all(e_pos[w] > lost_pos):
        return math.inf
    return settle_time(t, e_pos > lost_pos)


# ------------------------------------------------------------------ registered (SPEC §6, §6.1)
LOST_FRACTION = 0.1  # final share of the horizon over which e_pos > metrics.lost_pos means lost (SPEC §6)


@metric("iae_pos_post", unit="m·s", title="IAE pos. after T_tr", headline=True,
        help="sum of e_pos dt over W = [T_tr, T), after the start-up transient")
def _iae_pos_post(s: Signals) -> float:
    return iae_post(s.t, s.e_pos, s.dt, s.t_transient)


@metric("peak_err_post", unit="m", title="peak error after T_tr", headline=True, help="max e_pos over W")
def _peak_err_post(s: Signals) -> float:
    return peak_post(s.t, s.e_pos, s.t_transient)


def _onset(s: Signals) -> tuple[float, float]:
    return s.memo("onset", lambda: onset_response(s.t, s.e_pos, s.t_on, s.onset_window, s.tol_pos))


@metric("onset_peak", unit="m", title="onset peak", headline=True,
        help="max e_pos within the onset window after the disturbance onset, minus e_pos at the onset (n/a: no onset)")
def _onset_peak(s: Signals) -> float:
    return _onset(s)[0]


@metric("recovery_time", unit="s", title="recovery time", headline=True,
        help="first t - t_on from which e_pos stays within tol_pos to the end (n/a: no onset)")
def _recovery_time(s: Signals) -> float:
    return _onset(s)[1]


@metric("t_diverge", unit="s", title="time to failure",
        help="the time the run diverged or was lost (inf while it tracks)")
def _t_diverge(s: Signals) -> float:
    # lost is judged only after the shared transient (like the post-transient metrics): a run no
    # longer than T_tr has had no time to converge, so it is not declared lost
    return lost_time(s.t, s.e_pos, s.horizon, s.lost_pos, LOST_FRACTION) if s.horizon > s.t_transient else math.inf


@metric("iae_x", unit="m·s", title="IAE x_e", help="sum |x_e| dt")
def _iae_x(s: Signals) -> float:
    return iae(s.x_e, s.dt)


@metric("iae_y", unit="m·s", title="IAE y_e", help="sum |y_e| dt")
def _iae_y(s: Signals) -> float:
    return iae(s.y_e, s.dt)


@metric("iae_theta", unit="rad·s", title="IAE θ_e", help="sum |theta_e| dt")
def _iae_theta(s: Signals) -> float:
    return iae(s.theta_e, s.dt)


@metric("iae_pos", unit="m·s", title="IAE pos.", help="sum |e_pos| dt")
def _iae_pos(s: Signals) -> float:
    return iae(s.e_pos, s.dt)


@metric("ise_pos", unit="m²·s", title="ISE pos.", help="sum e_pos^2 dt")
def _ise_pos(s: Signals) -> float:
    return ise(s.e_pos, s.dt)


@metric("itae_pos", unit="m·s²", title="ITAE pos.", help="sum t |e_pos| dt")
def _itae_pos(s: Signals) -> float:
    return itae(s.t, s.e_pos, s.dt)


@metric("rmse_pos", unit="m", title="RMSE pos.", help="RMS of e_pos over the run")
def _rmse_pos(s: Signals) -> float:
    return rmse(s.e_pos)


@metric("conv_time", unit="s", title="conv. time",
        help="first t from which e_pos and |theta_e| stay within tolerance to the end")
def _conv_time(s: Signals) -> float:
    return conv_time(s.t, s.e_pos, s.theta_e, s.tol_pos, s.tol_theta)


@metric("ss_err_pos", unit="m", title="s.s. error", help="RMS of e_pos over the last 20 %")
def _ss_err_pos(s: Signals) -> float:
    return ss_err(s.t, s.e_pos, s.horizon, s.window_fraction)


@metric("reach_time", unit="s", title="reach time",
        help="first t from which ||s|| stays within tolerance to the end (0 by construction for the integral surface (18))")
def _reach_time(s: Signals) -> float:
    return reach_time(s.t, s.s_norm, s.tol_s)
