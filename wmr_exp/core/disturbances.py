"""Disturbances and uncertainties: a small registry of seeded, composable parts (SPEC §5).

A run's disturbance is a mapping ``name -> part``; every part modifies a shared
:class:`Scenario` (the arrays the engine reads). Each part draws from its own
random stream, seeded by the run's seed and the part's name, so adding one part
never changes another part's draws and the same seed gives the same run bit for bit.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from .fields import num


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

    @classmethod
    def nominal(cls, dt, n, m, inertia, b, r):
        t_half = np.arange(2 * n + 1) * (0.5 * dt)
        return cls(dt=dt, n=n, t_half=t_half, d_ext=np.zeros((2 * n + 1, 2)),
                   m_true=np.full(2 * n + 1, float(m)), i_true=np.full(2 * n + 1, float(inertia)),
                   b_true=float(b), r_true=float(r))


def part_rng(seed: int, name: str) -> np.random.Generator:
    """Independent, reproducible random stream of one part."""
    return np.random.default_rng([int(seed) & 0xFFFFFFFF, zlib.crc32(name.encode())])


@dataclass
class Constant:
    """Constant force F (N) and torque T (N m) from t_start (s) on."""

    F: float = num(1.0, unit="N")
    T: float = num(0.5, unit="N m")
    t_start: float = num(0.0, ge=0.0, unit="s")

    def apply(self, sc: Scenario, rng) -> None:
        on = sc.t_half >= self.t_start
        sc.d_ext[on] += (self.F, self.T)


@dataclass
class Sinusoidal:
    """tau_d_bar = (A sin(w t), A cos(w t)) (SPEC §5); A in N and N m, w in rad/s."""

    A: float = num(1.0, unit="N, N m")
    w: float = num(1.0, unit="rad/s")

    def apply(self, sc: Scenario, rng) -> None:
        sc.d_ext[:, 0] += self.A * np.sin(self.w * sc.t_half)
        sc.d_ext[:, 1] += self.A * np.cos(self.w * sc.t_half)


@dataclass
class Step:
    """A step of force F (N) and torque T (N m) at time t0 (s)."""

    t0: float = num(5.0, ge=0.0, unit="s")
    F: float = num(2.0, unit="N")
    T: float = num(1.0, unit="N m")

    def apply(self, sc: Scenario, rng) -> None:
        sc.d_ext[sc.t_half >= self.t0] += (self.F, self.T)


@dataclass
class RandomNoise:
    """Band-limited Gaussian force and torque: white noise through a zero-phase Butterworth
    low-pass of the given order and cutoff, drawn on the half-step grid, scaled to std_F, std_T."""

    std_F: float = num(0.5, ge=0.0, unit="N")
    std_T: float = num(0.25, ge=0.0, unit="N m")
    cutoff_hz: float = num(5.0, gt=0.0, unit="Hz")
    order: int = num(4, ge=1, le=10, integer=True)

    def check(self, dt: float, duration: float):
        """(key, what is allowed) when the cutoff is not below the half-step grid's Nyquist rate,
        or the horizon is too short for the zero-phase filter's padding."""
        if self.cutoff_hz >= 1.0 / dt:
            return "cutoff_hz", f"must be < {1.0 / dt:g} Hz (the Nyquist rate of the dt/2 grid)"
        need = 3 * (2 * ((self.order + 1) // 2) + 1) + 1  # scipy's sosfiltfilt default padlen + 1
        if 2 * round(duration / dt) + 1 <= need:
            return "order", f"needs sim.duration > {need * dt / 2:g} s for a zero-phase filter of this order"
        return None

    def apply(self, sc: Scenario, rng) -> None:
        fs = 2.0 / sc.dt
        sos = signal.butter(self.order, self.cutoff_hz, fs=fs, output="sos")
        band = signal.sosfiltfilt(sos, rng.standard_normal((sc.t_half.size, 2)), axis=0)
        band /= np.maximum(band.std(axis=0), 1e-300)
        sc.d_ext += band * (self.std_F, self.std_T)


@dataclass
class ParamMismatch:
    """True m, I, r scaled; a scale left null is drawn uniformly in [1 - bound, 1 + bound]."""

    bound_m: float = num(0.2, ge=0.0, le=0.9)
    bound_I: float = num(0.2, ge=0.0, le=0.9)
    bound_r: float = num(0.05, ge=0.0, le=0.9)
    m_scale: float | None = num(None, gt=0.0, optional=True)
    I_scale: float | None = num(None, gt=0.0, optional=True)
    r_scale: float | None = num(None, gt=0.0, optional=True)

    def apply(self, sc: Scenario, rng) -> None:
        scales = {}
        for key in ("m", "I", "r"):  # always draw all three: fixed stream use
            drawn = rng.uniform(-1.0, 1.0)
            given = getattr(self, f"{key}_scale")
            scales[key] = float(given) if given is not None else 1.0 + getattr(self, f"bound_{key}") * drawn
        sc.m_true *= scales["m"]
        sc.i_true *= scales["I"]
        sc.r_true *= scales["r"]
        sc.drawn.update({f"{k}_scale": v for k, v in scales.items()})


@dataclass
class Payload:
    """A payload of mass dm (kg) and inertia dI (kg m^2) is added at t0 (s)."""

    t0: float = num(10.0, ge=0.0, unit="s")
    dm: float = num(2.0, ge=0.0, unit="kg")
    dI: float = num(0.5, ge=0.0, unit="kg m^2")

    def apply(self, sc: Scenario, rng) -> None:
        on = sc.t_half >= self.t0
        sc.m_true[on] += self.dm
        sc.i_true[on] += self.dI


@dataclass
class Friction:
    """Viscous and Coulomb friction on v and omega, added to tau_d_bar."""

    viscous: float = num(0.5, ge=0.0, unit="N s/m")
    coulomb: float = num(0.2, ge=0.0, unit="N")
    viscous_w: float = num(0.1, ge=0.0, unit="N m s")
    coulomb_w: float = num(0.05, ge=0.0, unit="N m")

    def apply(self, sc: Scenario, rng) -> None:
        sc.friction += (self.viscous, self.coulomb, self.viscous_w, self.coulomb_w)


@dataclass
class MeasurementNoise:
    """White Gaussian noise on the measured (x, y, theta, v, omega), one draw per control sample."""

    std_pos: float = num(0.002, ge=0.0, unit="m")
    std_theta: float = num(0.002, ge=0.0, unit="rad")
    std_v: float = num(0.01, ge=0.0, unit="m/s")
    std_w: float = num(0.01, ge=0.0, unit="rad/s")

    def apply(self, sc: Scenario, rng) -> None:
        std = np.array([self.std_pos, self.std_pos, self.std_theta, self.std_v, self.std_w])
        draw = rng.standard_normal((sc.n, 5)) * std
        sc.noise = draw if sc.noise is None else sc.noise + draw


@dataclass
class Saturation:
    """Each wheel torque is clipped to [-tau_max, tau_max] (N m) before it reaches the plant."""

    tau_max: float = num(2.0, gt=0.0, unit="N m")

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


def apply_disturbances(sc: Scenario, parts: dict, seed: int) -> Scenario:
    """Apply validated parts (name -> part instance) in name order, each with its own stream."""
    for name in sorted(parts):
        parts[name].apply(sc, part_rng(seed, name))
    return sc
