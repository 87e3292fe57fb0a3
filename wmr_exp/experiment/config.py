"""Validated run configuration: the composed Hydra config checked against the dataclasses
that declare each part of a run (the plant :class:`~wmr_exp.core.model.PlantConfig`, the time
stepping :class:`~wmr_exp.core.simulate.SimConfig`, the loops', the disturbances', ...).

Every user mistake becomes one :class:`ConfigError` naming the key, the value and what
is allowed, before any work starts.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
import re
from dataclasses import dataclass, field
from typing import Any

from ..core.controllers.loop import PARTS, pair_signals
from ..core.controllers.registry import LoopError, find
from ..core.disturbances import DISTURBANCES
from ..core.engine_build import LoopCompileError
from ..core.fields import ConfigError, check_dataclass, choice, excerpt, num, shorten
from ..core.initial import ScenarioConfig
from ..core.metrics import MetricsConfig
from ..core.model import PlantConfig
from ..core.simulate import SimConfig
from ..core.trajectories import TRAJECTORIES

__all__ = ["ConfigError", "excerpt", "shorten", "validate", "RunConfig", "compile_check"]
MAX_SEED = 2**63 - 1  # metrics.parquet keeps seeds as int64
# peak memory of a run a control sample (simulation, metrics, writing its files), measured with
# /usr/bin/time on runs of 1e6 and 3e6 samples (~420 B) and rounded up
RUN_BYTES_PER_SAMPLE = 600


@dataclass
class OutputConfig:
    """What a run writes: series precision in timeseries.parquet, the MCAP and its log rate."""

    series_dtype: str = choice("float32", ("float32", "float64"))
    mcap: bool = field(default=True, metadata=dict(boolean=True))
    log_rate_hz: float = num(10.0, ge=0.0, unit="Hz")


@dataclass
class LimitsConfig:
    """Resources a run and a sweep may use (checked before anything starts; not part of a
    run's identity)."""

    run_memory_gb: float = num(4.0, gt=0.0, unit="GB")
    max_jobs: int = num(100_000, ge=1, integer=True)  # a multirun's jobs, counted before the grid is made


@dataclass
class CacheConfig:
    """Reuse of finished runs in a sweep."""

    force: bool = field(default=False, metadata=dict(boolean=True))


@dataclass
class ReportConfig:
    """The sweep report's settings (read by wmr_exp.report.settings; they change no run)."""

    reference: str | None = None  # the controller the report centres on; None: paper when swept, else the first
    claims: str = choice("auto", ("auto", "on", "off"))  # the paper's claims section
    verdict_runs: bool = field(default=False, metadata=dict(boolean=True))  # run the verdicts' extra runs


@dataclass
class ControllerConfig:
    """The two loops (:class:`wmr_exp.core.controllers.loop.Loop`) and their validated parameters."""

    name: str
    outer_kind: str
    outer: Any
    inner_kind: str
    inner: Any
    outer_loop: Any = None
    inner_loop: Any = None


@dataclass
class RunConfig:
    """Everything one run needs, validated."""

    controller: ControllerConfig
    trajectory_kind: str
    trajectory: dict
    disturbance: dict
    plant: PlantConfig
    sim: SimConfig
    output: OutputConfig = field(default_factory=OutputConfig)
    seed: int = 0
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    extra: dict = field(default_factory=dict)


def _check_trajectory(data):
    kind = data.get("kind")
    if kind not in TRAJECTORIES:
        raise ConfigError("trajectory.kind", kind, f"allowed: {', '.join(TRAJECTORIES)}")
    cls = TRAJECTORIES[kind]
    params = {k: v for k, v in data.items() if k != "kind"}
    sig = inspect.signature(cls)
    allowed = [p for p in sig.parameters if p != "self"]
    for key, value in params.items():
        if key not in allowed:
            raise ConfigError(f"trajectory.{key}", value,
                              f"unknown key for trajectory {kind}; allowed: {', '.join(allowed)}")
        if isinstance(value, bool):
            raise ConfigError(f"trajectory.{key}", value, "must not be a boolean")
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"trajectory.{key}", value, "must be finite")
    for name, p in sig.parameters.items():
        if p.default is inspect.Parameter.empty and name not in params:
            raise ConfigError(f"trajectory.{name}", None, f"required for trajectory {kind}")
    try:
        traj = _build_trajectory(cls, params)
    except (ValueError, TypeError, OSError) as exc:
        text = str(exc)
        named = [p for p in allowed if re.search(rf"\b{re.escape(p)}\b", text)]
        key = named[0] if named else ("path" if "path" in allowed else "")
        value = params.get(key, sig.parameters[key].default if key in sig.parameters else None)
        raise ConfigError(f"trajectory.{key}" if key else "trajectory", value, text) from None
    return kind, params, traj


def _build_trajectory(cls, params: dict):
    """``cls(**params)``; a trajectory read from a file is built once per process for the same
    file (path, size, modification time) and parameters: validating a run and running it share it."""
    path = params.get("path")
    if not isinstance(path, str) or not os.path.isfile(path):
        return cls(**params)
    st = os.stat(path)
    key = (cls, os.path.realpath(path), st.st_size, st.st_mtime_ns, st.st_ino,
           tuple(sorted((k, repr(v)) for k, v in params.items())))
    return _cached_trajectory(key, cls, tuple(params.items()))


@functools.lru_cache(maxsize=8)
def _cached_trajectory(key, cls, items):
    return cls(**dict(items))


def check_samples(sim: SimConfig, limits: LimitsConfig) -> None:
    """The sample count ``sim.duration / sim.dt`` must be a number the run can hold in memory."""
    samples = sim.duration / sim.dt
    limit_bytes = limits.run_memory_gb * 1e9
    max_samples = limit_bytes / RUN_BYTES_PER_SAMPLE
    if math.isfinite(samples) and samples <= max_samples:
        return
    need = "more than any memory holds" if not math.isfinite(samples) else \
        f"~{samples * RUN_BYTES_PER_SAMPLE / 1e9:.3g} GB of memory"
    raise ConfigError("sim.duration / sim.dt", _Text(f"{sim.duration:g} s / {sim.dt:g} s"),
                      f"{samples:.3g} samples, {need}; the limit is {limits.run_memory_gb:g} GB "
                      f"(limits.run_memory_gb), at most {max_samples:.3g} samples: shorten sim.duration, "
                      "raise sim.dt or raise the limit")


class _Text(str):
    """A value quoted as it is (no quotes) in a ConfigError."""

    def __repr__(self) -> str:
        return str(self)
def _check_held_out(tuned, seed: int) -> None:
    """A tuned preset (``controller.tuned``, written by ``+tune=NAME``) runs only on seeds it
    was not tuned on: evaluation seeds are held out."""
    if tuned is None:
        return
    if not isinstance(tuned, dict) or not isinstance(tuned.get("train_seeds"), list):
        raise ConfigError("controller.tuned", tuned, "must be the tuning record of a tuned preset (with train_seeds)")
    if seed in tuned["train_seeds"]:
        raise ConfigError("seed", seed, f"tuned {tuned.get('of', 'controller')} was tuned on seeds "
                                        f"{tuned['train_seeds']}; evaluate it on held-out seeds")


# keys of a loop's config node besides its parameters: its registered name, and the module that
# defines it (for a loop of one's own that is not installed with an entry point)
LOOP_KEYS = ("kind", "module")


def _check_loop(ctrl: dict, part: str):
    node = ctrl.get(part)
    if not isinstance(node, dict):
        raise ConfigError(f"controller.{part}", node, "must select a loop (controller/" + part + "=NAME)")
    try:
        loop = find(part, node.get("kind"), node.get("module"))
    except LoopError as exc:
        raise ConfigError(f"controller.{part}.{exc.key}", exc.value, exc.allowed) from None
    params = check_dataclass(loop.params, {k: v for k, v in node.items() if k not in LOOP_KEYS},
                             f"controller.{part}")
    return loop, params


def _check_controller(ctrl: dict) -> ControllerConfig:
    if not isinstance(ctrl, dict):
        raise ConfigError("controller", ctrl, "must be a mapping with keys name, outer, inner")
    for key in ctrl:
        if key not in ("name", *PARTS, "tuned"):
            raise ConfigError(f"controller.{key}", ctrl[key],
                              "unknown key; allowed keys in controller: name, outer, inner, tuned")
    outer_loop, outer = _check_loop(ctrl, "outer")
    inner_loop, inner = _check_loop(ctrl, "inner")
    try:
        pair_signals(outer_loop, inner_loop)
    except ValueError as exc:
        raise ConfigError("controller", f"{outer_loop.name}+{inner_loop.name}", str(exc)) from None
    name = str(ctrl.get("name", f"{outer_loop.name}+{inner_loop.name}"))
    return ControllerConfig(name, outer_loop.name, outer, inner_loop.name, inner, outer_loop, inner_loop)


def compile_check(run: RunConfig) -> None:
    """Compile (or load from the disk cache) the engine of the run's loops, so that a loop
    Numba cannot compile stops the command before any run: ConfigError naming its function."""
    from ..core.simulate import compile_engine

    try:
        compile_engine(run)
    except LoopCompileError as exc:
        raise loop_compile_error(exc) from None


def loop_compile_error(exc: LoopCompileError) -> ConfigError:
    """The ConfigError of a loop Numba cannot compile: key controller.outer / controller.inner."""
    return ConfigError(f"controller.{exc.part}" if exc.part else "controller", exc.name, str(exc))


def validate(cfg: dict) -> tuple[RunConfig, Any]:
    """Check a composed config (plain dict); return the RunConfig and the trajectory object."""
    if not isinstance(cfg, dict):
        raise ConfigError("config", cfg, "must be a mapping of keys (controller, trajectory, ...)")
    allowed_top = {"controller", "trajectory", "disturbance", "plant", "sim", "output", "seed", "sweep", "run", "cache",
                   "scenario", "metrics", "tune", "limits", "report"}
    for key in cfg:
        if key not in allowed_top:
            raise ConfigError(key, cfg[key], f"unknown top-level key; allowed: {', '.join(sorted(allowed_top))}")
    seed = cfg.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("seed", seed, "must be a whole number >= 0")
    if seed > MAX_SEED:
        raise ConfigError("seed", seed, f"must be <= 2^63 - 1 = {MAX_SEED}")
    controller = _check_controller(cfg.get("controller") or {})
    _check_held_out((cfg.get("controller") or {}).get("tuned"), seed)
    sim = check_dataclass(SimConfig, cfg.get("sim"), "sim")  # before any work: the sample count
    check_samples(sim, check_dataclass(LimitsConfig, cfg.get("limits"), "limits"))
    if sim.duration < sim.dt:
        raise ConfigError("sim.duration", sim.duration, f"must be >= sim.dt = {sim.dt:g} s")
    if abs(sim.n_steps * sim.dt - sim.duration) > 1e-9 * max(1.0, sim.duration):
        raise ConfigError("sim.duration", sim.duration, f"must be a whole number of steps sim.dt = {sim.dt:g} s")
    traj_data = cfg.get("trajectory")
    if not isinstance(traj_data, dict):
        raise ConfigError("trajectory", traj_data, f"must select a trajectory; allowed: {', '.join(TRAJECTORIES)}")
    traj_kind, traj_params, traj = _check_trajectory(traj_data)
    _check_reference(traj, sim)
    dist = cfg.get("disturbance") or {}
    if not isinstance(dist, dict):
        raise ConfigError("disturbance", dist, "must be a mapping name -> part")
    parts = {}
    for name, part in dist.items():
        if not isinstance(part, dict) or part.get("kind") not in DISTURBANCES:
            value = part.get("kind") if isinstance(part, dict) else part
            raise ConfigError(f"disturbance.{name}.kind", value, f"allowed: {', '.join(DISTURBANCES)}")
        params = {k: v for k, v in part.items() if k != "kind"}
        parts[name] = check_dataclass(DISTURBANCES[part["kind"]], params, f"disturbance.{name}")
    plant = check_dataclass(PlantConfig, cfg.get("plant"), "plant")
    for name, part in parts.items():
        problem = part.check(sim.dt, sim.duration) if hasattr(part, "check") else None
        if problem:
            key, allowed = problem
            raise ConfigError(f"disturbance.{name}.{key}", getattr(part, key), allowed)
    output = check_dataclass(OutputConfig, cfg.get("output"), "output")
    scenario = check_dataclass(ScenarioConfig, cfg.get("scenario"), "scenario")
    metrics = _check_metrics(check_dataclass(MetricsConfig, cfg.get("metrics"), "metrics"), sim)
    check_dataclass(CacheConfig, cfg.get("cache"), "cache")
    report = check_dataclass(ReportConfig, cfg.get("report"), "report")
    if report.reference is not None and not isinstance(report.reference, str):
        raise ConfigError("report.reference", report.reference, "must be a controller's name (text) or null")
    _check_sweep_node(cfg.get("sweep"))
    extra = {k: cfg[k] for k in ("sweep", "run", "cache", "limits") if k in cfg}
    run = RunConfig(controller, traj_kind, traj_params, parts, plant, sim, output, seed, scenario=scenario,
                    metrics=metrics, extra=extra)
    return run, traj


def _check_reference(traj, sim: SimConfig, samples: int = 2001) -> None:
    """The reference must be finite over the run's horizon (checked on a grid of ``samples``)."""
    import numpy as np

    t = np.linspace(0.0, sim.duration, samples)
    with np.errstate(all="ignore"):
        r = traj.evaluate(t)
        rows = np.array([r.x_r, r.y_r, r.theta_r, r.v_r, r.dv_r, r.ddv_r, r.omega_r, r.domega_r])
    bad = ~np.isfinite(rows).all(axis=0)
    if bad.any():
        raise ConfigError("trajectory", type(traj).__name__, f"the reference is not finite at t = "
                                                             f"{t[np.argmax(bad)]:.6g} s: check its parameters")
    speed = np.abs(rows[[3, 6]]).max(axis=0)  # v_r, omega_r: the divergence guard bounds the velocities
    if (speed >= sim.divergence_limit).any():
        raise ConfigError("trajectory", type(traj).__name__, f"the reference's speed reaches {speed.max():.3g} at t = "
                                                             f"{t[np.argmax(speed >= sim.divergence_limit)]:.6g} s, "
                                                             f"beyond sim.divergence_limit = {sim.divergence_limit:g}: "
                                                             "no run could be judged on it")


def _check_sweep_node(node) -> None:
    """``sweep``: what a sweep file names (``name``, a string) and whether a report is made."""
    if node is None:
        return
    if not isinstance(node, dict):
        raise ConfigError("sweep", node, "must be a mapping (name, report, presets, ...)")
    if not isinstance(node.get("report", True), bool):
        raise ConfigError("sweep.report", node["report"], "must be true or false")
    if node.get("name") is not None and not isinstance(node["name"], str):
        raise ConfigError("sweep.name", node["name"], "must be a name (text)")


def _check_metrics(m: MetricsConfig, sim: SimConfig) -> MetricsConfig:
    """The high-pass cut-off must lie below the Nyquist rate of the control samples. (A run
    shorter than ``t_transient`` is allowed: its post-transient metrics are NaN.)"""
    nyquist = 0.5 / sim.dt
    if m.hf_cutoff_hz >= nyquist:
        raise ConfigError("metrics.hf_cutoff_hz", m.hf_cutoff_hz,
                          f"must be < {nyquist:g} Hz (the Nyquist rate of sim.dt = {sim.dt:g} s)")
    return m
