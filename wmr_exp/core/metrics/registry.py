"""The metric registry: each per-run metric is a function of a run's :class:`Signals`,
registered with its name, unit, title and definition by :func:`metric` (SPEC §6, §6.1).

A metric is added in one file: a module of this package (or any module imported before the
run) with one decorated function; ``metrics.parquet`` gets its column, the report its title,
unit and definition.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Metric:
    """One registered metric: ``fn(signals) -> float``."""

    name: str
    unit: str           # SI, "1" for a dimensionless share
    title: str          # a short label (tables, figures)
    help: str           # its definition, one line
    fn: Callable
    headline: bool = False  # separates controllers (SPEC §6.1): the headline set, tested in the report


#: name -> Metric, in registration order (the built-in modules are imported in a fixed order)
METRICS: dict[str, Metric] = {}


def metric(name: str, *, unit: str, title: str, help: str, headline: bool = False):
    """Register the decorated ``fn(signals: Signals) -> float`` as metric ``name``."""
    def register(fn):
        if name in METRICS and METRICS[name].fn.__module__ != fn.__module__:
            raise ValueError(f"metric {name!r} of {fn.__module__} is already defined by {METRICS[name].fn.__module__}")
        METRICS[name] = Metric(name, unit, title, help, fn, headline)
        return fn
    return register


@dataclass
class Signals:
    """What a metric function reads: one run's series (SI units) and the metric settings.

    ``t`` sample times (N,), ``dt`` the control period, ``horizon`` T = N dt; ``e_pos`` =
    hypot(x_e, y_e), ``s_norm`` = hypot(s_1, s_2), ``tau`` (N, 2), ``xi`` (N, 3); ``t_on``
    the earliest disturbance onset (NaN: none); the rest are ``metrics.*``/``sim.*`` settings.
    """

    t: np.ndarray
    dt: float
    x_e: np.ndarray
    y_e: np.ndarray
    theta_e: np.ndarray
    s_1: np.ndarray
    s_2: np.ndarray
    tau: np.ndarray
    xi: np.ndarray
    t_on: float = math.nan
    tol_pos: float = 0.02
    tol_theta: float = 0.02
    tol_s: float = 0.01
    window_fraction: float = 0.2
    t_transient: float = 5.0
    onset_window: float = 5.0
    hf_cutoff_hz: float = 50.0
    lost_pos: float = 0.5

    def memo(self, key: str, fn: Callable):
        """``fn()`` computed once for this run (for metrics that share a computation)."""
        memo = self.__dict__.setdefault("_memo", {})
        if key not in memo:
            memo[key] = fn()
        return memo[key]

    @functools.cached_property
    def horizon(self) -> float:
        return self.t.size * self.dt

    @functools.cached_property
    def e_pos(self) -> np.ndarray:
        return np.hypot(self.x_e, self.y_e)

    @functools.cached_property
    def s_norm(self) -> np.ndarray:
        return np.hypot(self.s_1, self.s_2)
