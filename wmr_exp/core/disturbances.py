"""Disturbances and uncertainties: a small registry of seeded, composable parts (SPEC §5).

A run's disturbance is a mapping ``name -> part``; every part modifies a shared
:class:`Scenario` (the arrays the engine reads). Each part draws from its own
random stream, seeded by the run's seed and the part's name, so adding one part
never changes another part's draws and the same seed gives the same run bit for bit.

Every part declares a distribution of its parameters (``ranges``: parameter ->
[low, high]); with ``scenario.randomize`` on, each seed draws one instance from it
(:func:`instance`, from the part's own stream: a sub-stream, so the draws never shift
the part's noise). ``scenario.scale`` multiplies each part's magnitudes (field metadata
``magnitude``, :mod:`wmr_exp.core.fields`). A part with an onset says when
(:meth:`onset`), and whether a seed changes it (:meth:`stochastic`).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field, fields, replace

import numpy as np
from scipy import signal

from .fields import num, ranges, scale


@dataclass
class Scenario:
    """What the engine reads about the plant and its surroundings.

    ``t_half`` is the half-step grid t = j dt / 2, j = 0..2N. ``d_ext`` is the
    state-independent part of tau_d_bar = (F_d, T_d) on that grid (N, N m);
    ``m_true``, ``i_true`` the plant's mass and inertia there; ``friction`` the
    viscous and Coulomb coefficients (c_v, c_c, c_w, c_cw); ``noise`` the
    measurement noise on (x, y, theta, v, omega) at each control sample, or None.
    """

    dt: float
    n: int
    t_half: np.ndarray
    d_ext: np.ndarray
    m_true: np.ndarray
    i_true: np.ndarray
    b_true: float
    r_true: float
    friction: np.ndarray = field(default_factory=lambda: np.zeros(4))
    tau_max: float = np.inf
    noise: np.ndarray | None = None
    drawn: dict = field(default_factory=dict)
    onsets: list = field(default_factory=list)
    stochastic: bool = False

    @classmethod
    def nominal(cls, dt, n, m, inertia, b, r):
        t_half = np.arange(2 * n + 1) * (0.5 * dt)
        return cls(dt=dt, n=n, t_half=t_half, d_ext=np.zeros((2 * n + 1, 2)),
                   m_true=np.full(2 * n + 1, float(m)), i_true=np.full(2 * n + 1, float(inertia)),
                   b_true=float(b), r_true=float(r))


def part_rng(seed: int, name: str, *sub: int) -> np.random.Generator:
    """Independent, reproducible random stream of one part (``sub``: a sub-stream of it)."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(name.encode()), *sub])


DRAW_STREAM = 1  # the sub-stream of a part's parameter draws


class Part:
    """What every part shares: its distribution, its onset and whether a seed changes it."""

    def apply(self, sc: Scenario, rng) -> dict | None:
        """Change ``sc``; return the values the part drew itself (or None)."""
        raise NotImplementedError

    def onset(self) -> float | None:
        """Time (s) from which the part acts, when that is after the start; else None."""
        return None

    def stochastic(self) -> bool:
        """True when the part itself draws from its stream (noise, drawn scales)."""
        return False


@dataclass
class Constant(Part):
    """Constant force F (N) and torque T (N m) from t_start (s) on."""

    F: float = num(1.0, unit="N", magnitude="linear")
    T: float = num(0.5, unit="N m", magnitude="linear")
    t_start: float = num(0.0, ge=0.0, unit="s")
    ranges: dict = ranges()

    def onset(self):
        return self.t_start if self.t_start > 0 else None

    def apply(self, sc: Scenario, rng) -> None:
        on = sc.t_half >= self.t_start
        sc.d_ext[on] += (self.F, self.T)


@dataclass
class Sinusoidal(Part):
    """tau_d_bar = (A sin(w t + phase), A cos(w t + phase)) (SPEC §5, phase 0 the paper's);
    A in N and N m, w in rad/s, phase in rad."""

    A: float = num(1.0, unit="N, N m", magnitude="linear")
    w: float = num(1.0, unit="rad/s")
    phase: float = num(0.0, unit="rad")
    ranges: dict = ranges()

    def apply(self, sc: Scenario, rng) -> None:
        arg = self.w * sc.t_half + self.phase
        sc.d_ext[:, 0] += self.A * np.sin(arg)
        sc.d_ext[:, 1] += self.A * np.cos(arg)


@dataclass
class Step(Part):
    """A step of force F (N) and torque T (N m) at time t0 (s)."""

    t0: float = num(5.0, ge=0.0, unit="s")
    F: float = num(2.0, unit="N", magnitude="linear")
    T: float = num(1.0, unit="N m", magnitude="linear")
    ranges: dict = ranges()

    def onset(self):
        return self.t0 if self.t0 > 0 else None

    def apply(self, sc: Scenario, rng) -> None:
        sc.d_ext[sc.t_half >= self.t0] += (self.F, self.T)


@dataclass
class RandomNoise(Part):
    """Band-limited Gaussian force and torque: white noise through a zero-phase Butterworth
    low-pass of the given order and cutoff, drawn on the half-step grid, scaled to std_F, std_T."""

    std_F: float = num(0.5, ge=0.0, unit="N", magnitude="linear")
    std_T: float = num(0.25, ge=0.0, unit="N m", magnitude="linear")
    cutoff_hz: float = num(5.0, gt=0.0, unit="Hz")
    order: int = num(4, ge=1, le=10, integer=True)
    ranges: dict = ranges()

    def stochastic(self):
        return self.std_F > 0 or self.std_T > 0

    def check(self, dt: float, duration: float):
        """(key, what is allowed) when the cutoff (or the top of its range) is not below the
        half-step grid's Nyquist rate."""
        nyquist = 1.0 / dt
        if self.cutoff_hz >= nyquist:
            return "cutoff_hz", f"must be < {nyquist:g} Hz (the Nyquist rate of the dt/2 grid)"
        if max(self.ranges.get("cutoff_hz", [0.0])) >= nyquist:
            return "ranges", f"cutoff_hz must stay < {nyquist:g} Hz (the Nyquist rate of the dt/2 grid)"
        return None

    def apply(self, sc: Scenario, rng) -> None:
        # the white noise is drawn with a margin of 4 / cutoff_hz seconds on each side and the
        # filtered band cropped to the run: no edge transient of the zero-phase filter
        fs = 2.0 / sc.dt
        sos = signal.butter(self.order, self.cutoff_hz, fs=fs, output="sos")
        margin = int(math.ceil(4.0 * fs / self.cutoff_hz))
        white = rng.standard_normal((sc.t_half.size + 2 * margin, 2))
        band = signal.sosfiltfilt(sos, white, axis=0)[margin:margin + sc.t_half.size]
        band /= np.maximum(band.std(axis=0), 1e-300)
        sc.d_ext += band * (self.std_F, self.std_T)


@dataclass
class ParamMismatch(Part):
    """True m, I, r scaled; a scale left null is drawn uniformly in [1 - bound, 1 + bound]
    (the bounds are this part's distribution: it draws on every seed, randomize or not)."""

    bound_m: float = num(0.2, ge=0.0, le=0.9, magnitude="bound")
    bound_I: float = num(0.2, ge=0.0, le=0.9, magnitude="bound")
    bound_r: float = num(0.05, ge=0.0, le=0.9, magnitude="bound")
    m_scale: float | None = num(None, gt=0.0, optional=True, magnitude="deviation")
    I_scale: float | None = num(None, gt=0.0, optional=True, magnitude="deviation")
    r_scale: float | None = num(None, gt=0.0, optional=True, magnitude="deviation")
    ranges: dict = ranges()

    def stochastic(self):
        return any(getattr(self, f"{k}_scale") is None and getattr(self, f"bound_{k}") > 0 for k in ("m", "I", "r"))

    def apply(self, sc: Scenario, rng) -> None:
        scales = {}
        for key in ("m", "I", "r"):  # always draw all three: fixed stream use
            drawn = rng.uniform(-1.0, 1.0)
            given = getattr(self, f"{key}_scale")
            scales[key] = float(given) if given is not None else 1.0 + getattr(self, f"bound_{key}") * drawn
        sc.m_true *= scales["m"]
        sc.i_true *= scales["I"]
        sc.r_true *= scales["r"]
        return {f"{k}_scale": v for k, v in scales.items()}


@dataclass
class Payload(Part):
    """A payload of mass dm (kg) and inertia dI (kg m^2) is added at t0 (s)."""

    t0: float = num(10.0, ge=0.0, unit="s")
    dm: float = num(2.0, ge=0.0, unit="kg", magnitude="linear")
    dI: float = num(0.5, ge=0.0, unit="kg m^2", magnitude="linear")
    ranges: dict = ranges()

    def onset(self):
        return self.t0 if self.t0 > 0 else None

    def apply(self, sc: Scenario, rng) -> None:
        on = sc.t_half >= self.t0
        sc.m_true[on] += self.dm
        sc.i_true[on] += self.dI


@dataclass
class Friction(Part):
    """Viscous and Coulomb friction on v and omega, added to tau_d_bar."""

    viscous: float = num(0.5, ge=0.0, unit="N s/m", magnitude="linear")
    coulomb: float = num(0.2, ge=0.0, unit="N", magnitude="linear")
    viscous_w: float = num(0.1, ge=0.0, unit="N m s", magnitude="linear")
    coulomb_w: float = num(0.05, ge=0.0, unit="N m", magnitude="linear")
    ranges: dict = ranges()

    def apply(self, sc: Scenario, rng) -> None:
        sc.friction += (self.viscous, self.coulomb, self.viscous_w, self.coulomb_w)


@dataclass
class MeasurementNoise(Part):
    """White Gaussian noise on the measured (x, y, theta, v, omega), one draw per control sample."""

    std_pos: float = num(0.002, ge=0.0, unit="m", magnitude="linear")
    std_theta: float = num(0.002, ge=0.0, unit="rad", magnitude="linear")
    std_v: float = num(0.01, ge=0.0, unit="m/s", magnitude="linear")
    std_w: float = num(0.01, ge=0.0, unit="rad/s", magnitude="linear")
    ranges: dict = ranges()

    def stochastic(self):
        return any(v > 0 for v in (self.std_pos, self.std_theta, self.std_v, self.std_w))

    def apply(self, sc: Scenario, rng) -> None:
        std = np.array([self.std_pos, self.std_pos, self.std_theta, self.std_v, self.std_w])
        draw = rng.standard_normal((sc.n, 5)) * std
        sc.noise = draw if sc.noise is None else sc.noise + draw


@dataclass
class Saturation(Part):
    """Each wheel torque is clipped to [-tau_max, tau_max] (N m) before it reaches the plant
    (a larger ``scenario.scale`` is a tighter limit: tau_max / scale)."""

    tau_max: float = num(2.0, gt=0.0, unit="N m", magnitude="inverse")
    ranges: dict = ranges()

    def apply(self, sc: Scenario, rng) -> None:
        sc.tau_max = min(sc.tau_max, self.tau_max)


DISTURBANCES = {
    "constant": Constant,
    "sinusoidal": Sinusoidal,
    "step": Step,
    "random": RandomNoise,
    "param_mismatch": ParamMismatch,
    "payload": Payload,
    "friction": Friction,
    "measurement_noise": MeasurementNoise,
    "saturation": Saturation,
}


def drawable(cls) -> list[str]:
    """Parameters of a part that a range may cover: its real-valued fields."""
    return [f.name for f in fields(cls) if "gt" in f.metadata and not f.metadata.get("integer")]


def instance(part, name: str, seed: int, randomize: bool = False, s: float = 1.0):
    """The part a run uses: with ``randomize``, each parameter that has a range drawn
    uniformly in it (in field order, from the part's draw sub-stream); then every magnitude
    scaled by ``s`` (:func:`wmr_exp.core.fields.scale`). Returns (part, drawn values)."""
    values, drawn = {}, {}
    if randomize and part.ranges:
        rng = part_rng(seed, name, DRAW_STREAM)
        for key in drawable(type(part)):
            if key in part.ranges:
                lo, hi = part.ranges[key]
                values[key] = float(rng.uniform(lo, hi)) if hi > lo else float(lo)
                drawn[key] = hi > lo
    if s != 1.0:
        for f in fields(part):
            if f.metadata.get("magnitude"):
                values[f.name] = scale(f.metadata, values.get(f.name, getattr(part, f.name)), s)
    new = replace(part, **values) if values else part
    return new, {k: getattr(new, k) for k, varies in drawn.items() if varies}


def apply_disturbances(sc: Scenario, parts: dict, seed: int, randomize: bool = False, s: float = 1.0) -> Scenario:
    """Apply validated parts (name -> part instance) in name order, each with its own stream;
    record the drawn values (``sc.drawn['name_param']``), the onsets and whether a seed matters."""
    for name in sorted(parts):
        part, drawn = instance(parts[name], name, seed, randomize, s)
        sc.stochastic |= bool(drawn) or part.stochastic()
        drawn.update(part.apply(sc, part_rng(seed, name)) or {})  # apply returns what it drew itself
        sc.drawn.update({f"{name}_{k}": v for k, v in drawn.items()})
        if part.onset() is not None:
            sc.onsets.append(float(part.onset()))
    return sc
