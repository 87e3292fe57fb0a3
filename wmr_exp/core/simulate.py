"""From a validated run config to time series and metrics (no I/O)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import engine_build
from .columns import COLUMNS, D_1, D_2, LOOP_COLUMNS, OMEGA, T, TORQUE_COLUMNS, V, X_REF
from .controllers.loop import MU_C_DOT, loop_outputs, pair_signals, param_values
from .fields import choice, num
from .disturbances import Scenario, apply_disturbances
from .initial import initial_offsets, initial_state, shift_reference
from .metrics import diverged_metrics, run_metrics
from .status import DIVERGED, LOST, OK

FLOAT32_MAX = float(np.finfo(np.float32).max)
RECORDED = [COLUMNS.index(c) for c in ("x", "y", "theta", "v", "omega", "tau_1", "tau_2")]
RECORDED_KINEMATIC = [j for j in RECORDED if COLUMNS[j] not in TORQUE_COLUMNS]  # no torque rows
#: the metrics that are +inf in a run that ran well ("never": converged, reached, recovered, failed)
MAY_BE_INFINITE = frozenset({"conv_time", "reach_time", "recovery_time", "t_diverge"})


@dataclass
class SimConfig:
    """Time stepping (SPEC §3), divergence guard, logging and metric tolerances."""

    dt: float = num(1e-3, gt=0.0, le=0.1, unit="s")
    duration: float = num(20.0, gt=0.0, unit="s")
    mu_c_dot: str = choice("exact", MU_C_DOT)
    divergence_limit: float = num(1e4, gt=0.0)
    tol_pos: float = num(0.02, gt=0.0, unit="m")
    tol_theta: float = num(0.02, gt=0.0, unit="rad")
    tol_s: float = num(0.01, gt=0.0)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.dt))


@dataclass
class SimResult:
    """Series at every control sample (keys: columns.COLUMNS, then the loops' own signals),
    status and metrics.

    ``drawn``: the values this seed drew (disturbance parameters ``part_param``, initial
    offsets ``ic_dx, ic_dy, ic_dtheta``); ``info``: what the run's scenario was
    (``stochastic``: whether a seed changes it; ``t_onset``; ``dist_frac``); ``loops``: what
    each loop filled, :func:`wmr_exp.core.controllers.loop.loop_outputs`.
    """

    series: dict
    status: str
    metrics: dict
    drawn: dict = field(default_factory=dict)
    n_steps: int = 0
    info: dict = field(default_factory=dict)
    loops: dict = field(default_factory=dict)


def reference_array(traj, dt: float, n: int, stride: int) -> np.ndarray:
    """Reference (x_r, y_r, theta_r, v_r, v_r', v_r'', omega_r, omega_r') on t = j dt / stride."""
    t = np.arange(stride * n + 1) * (dt / stride)
    r = traj.evaluate(t)
    out = np.empty((t.size, 8))
    for j, col in enumerate((r.x_r, r.y_r, r.theta_r, r.v_r, r.dv_r, r.ddv_r, r.omega_r, r.domega_r)):
        out[:, j] = col
    return out


def fill_input_columns(out: np.ndarray, keep: int, dt: float, ref: np.ndarray, d_ext: np.ndarray,
                       fric: np.ndarray) -> None:
    """Fill the columns that follow from the inputs and the recorded (v, omega), for samples
    0..keep-1: t = k dt, the reference posture (ref at the samples), and the disturbance
    d = d_ext + friction(v, omega) (the arithmetic of :func:`wmr_exp.core.model.friction`)."""
    out[T, :keep] = np.arange(keep) * dt
    out[X_REF:X_REF + 3, :keep] = ref[:keep, :3].T  # x_ref, y_ref, theta_ref
    v, w = out[V, :keep], out[OMEGA, :keep]
    with np.errstate(all="ignore"):  # a diverged last sample may hold inf
        out[D_1, :keep] = d_ext[0:2 * keep:2, 0] + (fric[0] * v + fric[1] * np.sign(v))
        out[D_2, :keep] = d_ext[0:2 * keep:2, 1] + (fric[2] * w + fric[3] * np.sign(w))


def fill_absent_columns(out: np.ndarray, keep: int, inner) -> None:
    """The rows the inner loop does not fill: LOOP_COLUMNS' values (NaN, or 0 for xi_hat),
    and NaN torques under the ideal loop."""
    absent = [c for c in LOOP_COLUMNS if c not in inner.columns]
    absent += list(TORQUE_COLUMNS) if inner.kinematic else []
    for name in absent:
        out[COLUMNS.index(name), :keep] = LOOP_COLUMNS.get(name, np.nan)


def output_rows(ctrl) -> int:
    """Rows of the engines' ``out``: the columns, then one a signal of either loop."""
    return len(COLUMNS) + len(pair_signals(ctrl.outer_loop, ctrl.inner_loop))


def loop_args(ctrl) -> tuple:
    """(op, oz0, ip, iz0): the outer and inner loop's parameters and initial states as the
    plain tuples the engines take."""
    o, i = ctrl.outer_loop, ctrl.inner_loop
    return (param_values(ctrl.outer), o.initial_state(ctrl.outer),
            param_values(ctrl.inner), i.initial_state(ctrl.inner))


def _engine_args(run, ref, sc: Scenario, out: np.ndarray, largs: tuple, state0=None) -> tuple:
    sim, plant = run.sim, run.plant
    op, oz, ip, iz = largs
    noise = sc.noise if sc.noise is not None else np.zeros((1, 5))
    if state0 is None:
        state0 = np.array([*plant.q0, *plant.mu0], dtype=float)
    if run.controller.inner_loop.kinematic:
        return (sc.n, sim.dt, ref, noise, sc.noise is not None, op, oz, state0, sim.divergence_limit, out)
    return (sc.n, sim.dt, ref, sc.d_ext, sc.m_true, sc.i_true, sc.b_true, sc.r_true,
            sc.friction, sc.tau_max, noise, sc.noise is not None,
            np.array([plant.m, plant.I, plant.b, plant.r]), op, oz, ip, iz,
            MU_C_DOT.index(sim.mu_c_dot), state0, sim.divergence_limit, out)


def compile_engine(run) -> None:
    """Compile (or load from the disk cache) the engine of the run's pair of loops, without
    simulating: a LoopCompileError names the loop function Numba cannot compile."""
    plant, ctrl = run.plant, run.controller
    sc = Scenario.nominal(run.sim.dt, 0, plant.m, plant.I, plant.b, plant.r)
    ref = np.zeros((1, 8))
    largs = loop_args(ctrl)
    engine_build.call(ctrl.outer_loop, ctrl.inner_loop,
                      _engine_args(run, ref, sc, np.empty((output_rows(ctrl), 0)), largs,
                                   initial_state(plant.q0, plant.mu0, {}, (0.0, 0.0))), largs)


def authority(tau_a: float, b: float, r: float) -> tuple[float, float]:
    """Control authority: the force (N) and torque (N m) that both wheels at ``tau_a`` per
    wheel produce through B_bar = (1/r) [[1, 1], [b, -b]] (10): ``(2 tau_a / r, 2 b tau_a / r)``."""
    return 2.0 * tau_a / r, 2.0 * b * tau_a / r


def dist_fraction(d_1, d_2, f_a: float, t_a: float) -> float:
    """Peak of the applied disturbance as a share of the authority, ``max_k max(|d_1|/F_A, |d_2|/T_A)``."""
    with np.errstate(invalid="ignore"):
        return max(float(np.nanmax(np.abs(d_1), initial=0.0)) / f_a,
                   float(np.nanmax(np.abs(d_2), initial=0.0)) / t_a)


def simulate(run, traj) -> SimResult:
    """Simulate one run (SPEC §3) and compute its metrics (SPEC §6) from full-rate signals."""
    sim, plant, ctrl, scen, mcfg = run.sim, run.plant, run.controller, run.scenario, run.metrics
    n, dt = sim.n_steps, sim.dt
    stride = 2 if ctrl.inner_loop.kinematic else 1  # the kinematic engine's reference is on half steps
    frame = (scen.offset_x, scen.offset_y)
    ref = shift_reference(reference_array(traj, dt, n, stride), frame)
    sc = Scenario.nominal(dt, n, plant.m, plant.I, plant.b, plant.r)
    apply_disturbances(sc, run.disturbance, run.seed, scen.randomize, scen.scale)
    ic = initial_offsets(run.seed, scen.ic_pos, scen.ic_heading)
    drawn = {**sc.drawn, **{f"ic_{k}": v for k, v in ic.items()}}
    state0 = initial_state(plant.q0, plant.mu0, ic, frame)
    out = np.empty((output_rows(ctrl), n))
    largs = loop_args(ctrl)
    n_done, status = engine_build.call(ctrl.outer_loop, ctrl.inner_loop,
                                       _engine_args(run, ref, sc, out, largs, state0), largs)
    if not status:  # a state or torque too large for timeseries.parquet's float32 is exploding too
        rows = RECORDED_KINEMATIC if ctrl.inner_loop.kinematic else RECORDED  # the rows the engine wrote
        big = np.flatnonzero(np.nanmax(np.abs(out[rows, :n]), axis=0) > FLOAT32_MAX)
        if big.size:
            n_done, status = int(big[0]), 1
    keep = n_done + 1 if status else n  # a diverged run keeps the sample that diverged
    fill_input_columns(out, keep, dt, ref[::stride], sc.d_ext, sc.friction)
    fill_absent_columns(out, keep, ctrl.inner_loop)
    names = [*COLUMNS, *(name for _, name, _ in pair_signals(ctrl.outer_loop, ctrl.inner_loop))]
    series = {name: out[j, :keep] for j, name in enumerate(names)}
    loops = loop_outputs(ctrl.outer_loop, ctrl.inner_loop)
    f_a, t_a = authority(min(scen.tau_authority, sc.tau_max), plant.b, plant.r)
    info = {"stochastic": bool(sc.stochastic or ic),
            "t_onset": min(sc.onsets) if sc.onsets else math.nan,
            "dist_frac": dist_fraction(series[COLUMNS[D_1]], series[COLUMNS[D_2]], f_a, t_a)}
    if status:
        return SimResult(series, DIVERGED, diverged_metrics(float(series["t"][-1])), drawn, n, info, loops)
    metrics = run_metrics(series, dt, tol_pos=sim.tol_pos, tol_theta=sim.tol_theta, tol_s=sim.tol_s,
                          t_transient=mcfg.t_transient, onset_window=mcfg.onset_window,
                          hf_cutoff_hz=mcfg.hf_cutoff_hz, lost_pos=mcfg.lost_pos, onsets=sc.onsets)
    overflow = [k for k, v in metrics.items() if math.isinf(v) and k not in MAY_BE_INFINITE]
    if overflow:  # e.g. the effort of torques whose squares overflow: never an ok run
        info["non_finite"] = ",".join(overflow)
        return SimResult(series, DIVERGED, diverged_metrics(float(series["t"][-1])), drawn, n, info, loops)
    return SimResult(series, LOST if math.isfinite(metrics["t_diverge"]) else OK, metrics, drawn, n, info, loops)
