"""What every disturbance part shares: the scenario it changes, its random streams, its
distribution and scale, and the registry (SPEC §5).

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

import zlib
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ..fields import drawable, scale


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


#: kind -> part class, filled by :func:`disturbance` (one file a kind in this package)
DISTURBANCES: dict[str, type] = {}


def disturbance(kind: str, summary: str):
    """Register the decorated part dataclass as disturbance ``kind`` (``disturbance=KIND``);
    ``summary`` says in a line what it does to the plant (the report's setup table)."""
    def register(cls):
        if kind in DISTURBANCES and DISTURBANCES[kind] is not cls:
            raise ValueError(f"disturbance {kind!r} of {cls.__module__} is already defined by "
                             f"{DISTURBANCES[kind].__module__}")
        cls.kind, cls.summary = kind, summary
        DISTURBANCES[kind] = cls
        return cls
    return register


def config_node(cls) -> dict:
    """The config node of a part kind, from its dataclass: ``{kind: {kind, parameters, ranges}}``."""
    from dataclasses import asdict

    return {cls.kind: {"kind": cls.kind, **asdict(cls())}}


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
