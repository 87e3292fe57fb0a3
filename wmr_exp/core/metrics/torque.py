"""Torque metrics (SPEC §6, §6.1): chattering as an amount (``chatter_rms``), a rate
(``switch_rate``), a variation and a share, the control effort and the peak."""

from __future__ import annotations

import math

import numpy as np

from ._window import check_dt, post_window, same_length, second_half, torque, vec
from .registry import Signals, metric

#: Order of the zero-phase Butterworth high-pass of ``chatter_rms`` (SPEC §6.1).
HP_ORDER = 4


def chattering_tv(t, tau, dt: float) -> float:
    """Total variation of the torque per second over the second half of the run.

    With ``T = N dt`` the window is the samples with ``t_k >= t_0 + T/2`` (the
    settled part), ``k = k0 .. N-1``, and

    ``TV = sum_{k=k0}^{N-2} ||tau_{k+1} - tau_k||_1 / ((N_W - 1) dt)``,

    ``N_W = N - k0`` the window's samples: a variation per second of the window
    (SPEC §6.1).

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
    t, tau, dt = vec(t, "t"), torque(tau), check_dt(dt)
    same_length(t, tau.shape[0], "tau")
    w = tau[second_half(t, dt)]
    n_diff = w.shape[0] - 1
    if n_diff < 1:
        return math.nan
    return float(np.sum(np.abs(np.diff(w, axis=0))) / (n_diff * dt))


def chattering_hf(t, tau, dt: float, f_cut: float = 50.0) -> float:
    """Share of the torque's power above ``f_cut`` over the second half of the run.

    Window as in :func:`chattering_tv`.  Each channel has its window mean
    removed and its one-sided periodogram ``P_c(f)`` taken (boxcar window, so
    the split is the exact Parseval split of the window's DFT); then

    ``HF = sum_c sum_{f > f_cut} P_c(f) / sum_c sum_{f > 0} P_c(f)``

    (channels summed, DC excluded).  A share ignores the amount: a chattering of
    0.001 N·m and one of 100 N·m both score ~1; :func:`chatter_rms` is the amount.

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
    t, tau, dt = vec(t, "t"), torque(tau), check_dt(dt)
    same_length(t, tau.shape[0], "tau")
    w = tau[second_half(t, dt)]
    if w.shape[0] < 2 or not np.all(np.isfinite(w)):
        return math.nan
    x = w - w.mean(axis=0)
    scale = max(1.0, float(np.max(np.abs(w))))
    if float(np.max(np.abs(x))) <= 1e-12 * scale:
        return 0.0
    from scipy import signal  # here: scipy.signal costs ~1.5 s to import, a command that runs nothing needs none

    f, p = signal.periodogram(x, fs=1.0 / dt, window="boxcar", detrend=False, axis=0)
    total = float(np.sum(p[f > 0.0]))
    if total <= 0.0:
        return 0.0
    return float(np.sum(p[f > f_cut]) / total)


def highpass(x, dt: float, f_cut: float, order: int = HP_ORDER) -> np.ndarray:
    """Zero-phase Butterworth high-pass of each column of ``x`` (``scipy.signal.butter``
    of ``order``, applied forward and backward by ``sosfiltfilt``: the magnitude response
    is squared, ``|H(f)|^2`` with ``|H|^2 = 1 / (1 + (tan(pi f_c dt) / tan(pi f dt))^(2 order))``)."""
    fs = 1.0 / check_dt(dt)
    if not 0.0 < f_cut < fs / 2:
        raise ValueError(f"f_cut must be in (0, {fs / 2:g}) Hz (the Nyquist rate), got {f_cut}")
    from scipy import signal

    sos = signal.butter(order, f_cut, btype="highpass", fs=fs, output="sos")
    return signal.sosfiltfilt(sos, x, axis=0)


def chatter_rms(t, tau, dt: float, t_transient: float, f_cut: float = 50.0) -> float:
    """Chattering as an amount: RMS over ``W`` of the torque's content above ``f_cut``.

    The torque over ``W = [t_0 + T_tr, T)`` is high-passed on each wheel by
    :func:`highpass` (order 4, zero phase), and the RMS of the 2-vector taken:
    ``sqrt( (1/N_W) sum_{k in W} ||hp(tau)_k||_2^2 )``.  A sine of amplitude ``A`` at
    ``f >> f_cut`` on one wheel gives ``A / sqrt(2)``, on both wheels ``A``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    tau : array_like, shape (N, 2)
        Wheel torques in N·m.
    dt : float
        Sample period in s.
    t_transient : float
        ``T_tr`` in s.
    f_cut : float, default 50.0
        ``metrics.hf_cutoff_hz`` in Hz, below the Nyquist rate ``1 / (2 dt)``.

    Returns
    -------
    float
        In N·m; ``nan`` if ``W`` is too short for the filter's padding or holds
        non-finite values.
    """
    t, tau, dt = vec(t, "t"), torque(tau), check_dt(dt)
    same_length(t, tau.shape[0], "tau")
    w = tau[post_window(t, t_transient)]
    if w.shape[0] <= 3 * (2 * HP_ORDER + 1) or not np.all(np.isfinite(w)):  # sosfiltfilt's default padding
        return math.nan
    hp = highpass(w, dt, f_cut)
    return float(np.sqrt(np.mean(np.sum(hp * hp, axis=1))))


def switch_rate(t, tau, dt: float, t_transient: float) -> float:
    """Sign changes of ``tau_{k+1} - tau_k`` per second over ``W``, mean of the channels.

    On each channel the differences over ``W`` that are exactly 0 (a held or clipped
    torque) are dropped and the changes of sign between consecutive remaining ones
    counted; the count is divided by the window's duration ``(N_W - 1) dt``.  A sine of
    frequency ``f`` gives ``2 f`` (one change at every extremum); a torque that
    alternates every sample gives ``1 / dt``.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times in s.
    tau : array_like, shape (N, 2)
        Wheel torques in N·m.
    dt : float
        Sample period in s.
    t_transient : float
        ``T_tr`` in s.

    Returns
    -------
    float
        In 1/s; ``nan`` if ``W`` has fewer than two samples or non-finite values.
    """
    t, tau, dt = vec(t, "t"), torque(tau), check_dt(dt)
    same_length(t, tau.shape[0], "tau")
    w = tau[post_window(t, t_transient)]
    if w.shape[0] < 2 or not np.all(np.isfinite(w)):
        return math.nan
    duration = (w.shape[0] - 1) * dt
    rates = []
    for c in range(w.shape[1]):
        s = np.sign(np.diff(w[:, c]))
        s = s[s != 0]
        rates.append(np.count_nonzero(s[1:] != s[:-1]) / duration)
    return float(np.mean(rates))


def control_effort(tau, dt: float) -> float:
    """Control effort ``sum_k ||tau_k||_2^2 dt`` over all samples (SPEC §6.1; was ``energy``).

    It is an effort, not an energy (mechanical energy would be ``sum |tau . omega_wheels| dt``).

    Parameters
    ----------
    tau : array_like, shape (N, 2)
        Wheel torques in N·m (1-D = one channel).
    dt : float
        Sample period in s.

    Returns
    -------
    float
        In N²·m²·s.
    """
    tau = torque(tau)
    return float(np.sum(tau * tau) * check_dt(dt))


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
    return float(np.max(np.abs(torque(tau))))


def peak_torque_post(t, tau, t_transient: float) -> float:
    """Largest absolute torque over the post-transient window ``W = [t_0 + T_tr, T)``: what a
    controller needs once the shared start-up is over (``nan`` for a run no longer than T_tr)."""
    t, tau = vec(t, "t"), torque(tau)
    same_length(t, tau.shape[0], "tau")
    w = tau[post_window(t, t_transient)]
    return float(np.max(np.abs(w))) if w.size else math.nan


# ------------------------------------------------------------------ registered (SPEC §6, §6.1)
@metric("chatter_rms", unit="N·m", title="chatter RMS", headline=True,
        help="RMS over W of the torque above the cut-off (zero-phase Butterworth high-pass, order 4)")
def _chatter_rms(s: Signals) -> float:
    return chatter_rms(s.t, s.tau, s.dt, s.t_transient, s.hf_cutoff_hz)


@metric("control_effort", unit="N²·m²·s", title="control effort", headline=True, help="sum ||tau||^2 dt over the run")
def _control_effort(s: Signals) -> float:
    return control_effort(s.tau, s.dt)


@metric("switch_rate", unit="1/s", title="switch rate",
        help="sign changes of tau_(k+1) - tau_k per second over W, mean of the wheels")
def _switch_rate(s: Signals) -> float:
    return switch_rate(s.t, s.tau, s.dt, s.t_transient)


@metric("chattering_tv", unit="N·m/s", title="chatter TV", help="torque total variation per second over the second half")
def _chattering_tv(s: Signals) -> float:
    return chattering_tv(s.t, s.tau, s.dt)


@metric("chattering_hf", unit="1", title="chatter HF", help="share of the torque power above the cut-off over the second half")
def _chattering_hf(s: Signals) -> float:
    return chattering_hf(s.t, s.tau, s.dt, s.hf_cutoff_hz)


@metric("peak_torque", unit="N·m", title="peak torque", help="max |tau_i|")
def _peak_torque(s: Signals) -> float:
    return peak_torque(s.tau)


@metric("peak_torque_post", unit="N·m", title="peak torque after T_tr", help="max |tau_i| over W")
def _peak_torque_post(s: Signals) -> float:
    return peak_torque_post(s.t, s.tau, s.t_transient)
