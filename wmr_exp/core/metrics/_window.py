"""Array checks and the time windows the metrics use (see the package docstring)."""

from __future__ import annotations

import numpy as np

_WINDOW_SLACK = 1e-9  # relative to the time span: rounding in k * dt never moves a sample across a window edge


def vec(x, name: str = "array") -> np.ndarray:
    """``x`` as a non-empty 1-D float array."""
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        raise ValueError(f"{name} must be 1-D, got shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"{name} must not be empty")
    return a


def torque(tau) -> np.ndarray:
    """Torque as an ``(N, n_channels)`` float array (1-D input = one channel)."""
    a = np.asarray(tau, dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[0] == 0:
        raise ValueError(f"tau must have shape (N, channels), got {np.shape(tau)}")
    return a


def check_dt(dt: float) -> float:
    dt = float(dt)
    if not dt > 0.0:
        raise ValueError(f"dt must be positive, got {dt}")
    return dt


def same_length(t: np.ndarray, n: int, name: str) -> None:
    if t.size != n:
        raise ValueError(f"t and {name} differ in length: {t.size} != {n}")


def tail_mask(t: np.ndarray, start: float) -> np.ndarray:
    """Boolean mask of the samples with ``t_k >= start`` (up to rounding)."""
    span = float(t[-1] - t[0]) if t.size > 1 else 1.0
    slack = _WINDOW_SLACK * max(abs(span), 1e-300)
    return t >= start - slack


def until_mask(t: np.ndarray, end: float) -> np.ndarray:
    """Boolean mask of the samples with ``t_k <= end`` (up to rounding)."""
    span = float(t[-1] - t[0]) if t.size > 1 else 1.0
    return t <= end + _WINDOW_SLACK * max(abs(span), 1e-300)


def second_half(t: np.ndarray, dt: float) -> np.ndarray:
    """Mask of the second half of the horizon: ``t_k >= t_0 + T/2``, ``T = N dt``."""
    return tail_mask(t, t[0] + 0.5 * t.size * dt)


def post_window(t: np.ndarray, t_transient: float) -> np.ndarray:
    """Mask of ``W = [t_0 + T_tr, T)``, the run after the start-up transient (SPEC §6.1)."""
    if not t_transient >= 0.0:
        raise ValueError(f"t_transient must be >= 0, got {t_transient}")
    return tail_mask(t, t[0] + float(t_transient))
