"""What a control loop is, and how the engines call it.

A loop (outer or inner) is one module: its parameter dataclass (the single source of its
defaults, ranges and units, written with :mod:`wmr_exp.core.fields`), its state, its step
function and the time-series columns it fills, registered under a name by decorating the
step with :func:`outer_loop` or :func:`inner_loop`. The engines are generated per pair of
loops (:mod:`wmr_exp.core.engines`) and call the step once per control period, at t_k:

outer (kinematic) loop
    ``step(p, z, u) -> (v_c, omega_c, v_c', omega_c', z_next)``, ``u`` an :class:`OuterIn`;
    (v_c', omega_c') is the exact derivative of mu_c along the measured motion (SPEC §2).
inner (torque) loop
    ``step(p, z, u) -> (tau_1, tau_2, z_next, (c_1, ..., c_m))``, ``u`` an :class:`InnerIn`;
    the torque is held over [t_k, t_k + dt]; ``c_j`` is the value at t_k of the j-th of the
    loop's ``columns`` (names from :data:`wmr_exp.core.columns.LOOP_COLUMNS`).

``p`` holds the parameters as a named tuple with the dataclass's field names (a ``choice``
as the index of its option, a ``vector`` as a tuple of floats, a boolean as a bool); ``z``
the state as a named tuple with the loop's ``state`` names; ``z_next`` is the state at
t_{k+1} as a tuple of floats in the same order (a loop without state returns ``z``). The
step and every routine it calls must compile in Numba's nopython mode: decorate helpers
with :func:`wmr_exp.core.jit.scalar` (or ``numba.njit``).
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass, field, fields
from typing import Callable

from ..columns import LOOP_COLUMNS
from ..jit import scalar

OuterIn = namedtuple("OuterIn", (
    "x", "y", "theta", "v", "omega",        # measured posture and velocities (m, rad, m/s, rad/s)
    "x_e", "y_e", "theta_e",                # tracking error (6), theta_e wrapped to (-pi, pi]
    "x_r", "y_r", "theta_r",                # reference posture
    "v_r", "dv_r", "ddv_r", "omega_r", "domega_r",  # reference twist and its derivatives
    "k", "dt"))                             # sample index (t_k = k dt) and control period (s)
InnerIn = namedtuple("InnerIn", (
    "x", "y", "theta", "v", "omega",        # measured posture and velocities
    "x_e", "y_e", "theta_e",                # tracking error (6) of the measured posture, as in OuterIn
    "v_c", "omega_c", "dv_c", "domega_c",   # mu_c of the outer loop and mu_c' (SPEC §2)
    "v_e", "omega_e",                       # mu_e = mu_c - mu
    "m", "I", "b", "r",                     # the controller's nominal model (kg, kg m^2, m, m)
    "k", "dt"))
PARTS = ("outer", "inner")
# what InnerIn.dv_c, domega_c hold (sim.mu_c_dot): the outer loop's exact derivative, or a
# backward difference of mu_c over one period, 0 at the first sample (SPEC §2)
MU_C_DOT = ("exact", "backward")
MU_C_DOT_EXACT, MU_C_DOT_BACKWARD = (MU_C_DOT.index(m) for m in MU_C_DOT)


def param_values(params) -> tuple:
    """A parameter dataclass as the plain tuple the engines take, in field order."""
    out = []
    for f in fields(params):
        value, meta = getattr(params, f.name), f.metadata
        if "choices" in meta:
            out.append(meta["choices"].index(value))
        elif "length" in meta:
            out.append(tuple(float(v) for v in value))
        elif meta.get("boolean"):
            out.append(bool(value))
        elif value is None:
            out.append(math.nan)
        else:
            out.append(int(value) if meta.get("integer") else float(value))
    return tuple(out)


def _zeros(state):
    return lambda params: (0.0,) * len(state)


@dataclass(eq=False)
class Loop:
    """A registered loop: see the module docstring. ``init(params)`` gives the state at t_0."""

    part: str
    name: str
    params: type
    step: Callable | None
    state: tuple = ()
    init: Callable | None = None
    columns: tuple = ()
    kinematic: bool = False  # the ideal inner loop mu = mu_c: no step, the kinematic engine
    module: str = ""
    param_tuple: type = field(init=False, repr=False)
    state_tuple: type = field(init=False, repr=False)

    def __post_init__(self):
        if self.part not in PARTS:
            raise ValueError(f"loop {self.name!r}: part must be one of {PARTS}, not {self.part!r}")
        bad = [c for c in self.columns if c not in LOOP_COLUMNS]
        if bad:
            raise ValueError(f"{self.part} loop {self.name!r}: columns {bad} are not loop columns; "
                             f"allowed: {', '.join(LOOP_COLUMNS)}")
        if len(set(self.columns)) != len(self.columns) or len(set(self.state)) != len(self.state):
            raise ValueError(f"{self.part} loop {self.name!r}: repeated column or state name")
        self.state, self.columns = tuple(self.state), tuple(self.columns)
        if self.init is None:
            self.init = _zeros(self.state)
        self.module = self.module or getattr(getattr(self.step, "py_func", self.step), "__module__", "") \
            or self.params.__module__
        self.param_tuple = namedtuple(f"{self.params.__name__}Tuple", [f.name for f in fields(self.params)])
        self.state_tuple = namedtuple(f"{self.params.__name__}State", self.state)

    def defaults(self) -> dict:
        """The parameter dataclass's defaults, as a plain mapping (the config node)."""
        from dataclasses import asdict

        return asdict(self.params())

    def initial_state(self, params) -> tuple:
        z0 = tuple(float(v) for v in self.init(params))
        if len(z0) != len(self.state):
            raise ValueError(f"{self.part} loop {self.name!r}: init gave {len(z0)} values for the "
                             f"{len(self.state)} state names {self.state}")
        return z0


def _decorator(part, name, params, state, init, columns):
    def register_step(fn):
        from .registry import register

        step = scalar(fn)
        register(Loop(part, name, params, step, tuple(state), init, tuple(columns)))
        return step
    return register_step


def outer_loop(name: str, params: type, *, state=(), init=None):
    """Register the decorated function as the step of outer loop ``name`` (module docstring)."""
    return _decorator("outer", name, params, state, init, ())


def inner_loop(name: str, params: type, *, state=(), init=None, columns=()):
    """Register the decorated function as the step of inner loop ``name`` (module docstring)."""
    return _decorator("inner", name, params, state, init, columns)
