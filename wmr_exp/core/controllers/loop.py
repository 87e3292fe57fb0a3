"""What a control loop is, and how the engines call it.

A loop (outer or inner) is one module: its parameter dataclass (the single source of its
defaults, ranges and units, written with :mod:`wmr_exp.core.fields`), its state, its step
function, the shared time-series columns it fills and the signals of its own it logs,
registered under a name by decorating the step with :func:`outer_loop` or
:func:`inner_loop`. The engines are generated per pair of loops
(:mod:`wmr_exp.core.engine_build`) and call the step once per control period, at t_k:

outer (kinematic) loop
    ``step(p, z, u) -> (v_c, omega_c, v_c', omega_c', z_next)``, ``u`` an :class:`OuterIn`;
    (v_c', omega_c') is the exact derivative of mu_c along the measured motion (SPEC §2).
    An outer loop that declares ``signals`` returns them as a sixth element,
    ``(v_c, omega_c, v_c', omega_c', z_next, (g_1, ..., g_q))``.
inner (torque) loop
    ``step(p, z, u) -> (tau_1, tau_2, z_next, (c_1, ..., c_m, g_1, ..., g_q))``, ``u`` an
    :class:`InnerIn`; the torque is held over [t_k, t_k + dt]; ``c_j`` is the value at t_k of
    the j-th of the loop's ``columns`` (names from :data:`wmr_exp.core.columns.LOOP_COLUMNS`),
    ``g_j`` that of the j-th of its ``signals``, after the columns.

``signals`` are the loop's own logged outputs, ``((name, unit), ...)``: e.g.
``signals=(("d_obs_v", "m/s^2"), ("d_obs_w", "rad/s^2"))``. A name is an identifier that
is not a column of the series (:data:`wmr_exp.core.columns.COLUMNS`) nor ``timestamp``;
a unit is a short string (``"1"`` for a dimensionless signal). Each becomes a column of the
run's series under its name (``timeseries.parquet``) and a field of the run's MCAP topic
``/loop/outer`` or ``/loop/inner``; the run records which shared columns and which signals
each loop filled (:func:`loop_outputs`). In the outer loop the values are taken where the
loop is evaluated at t_k along the measured motion (the call that gives mu_c').

``p`` holds the parameters as a named tuple with the dataclass's field names (a ``choice``
as the index of its option, a ``vector`` as a tuple of floats, a boolean as a bool); ``z``
the state as a named tuple with the loop's ``state`` names; ``z_next`` is the state at
t_{k+1} as a tuple of floats in the same order (a loop without state returns ``z``). The
step and every routine it calls must compile in Numba's nopython mode: decorate helpers
with :func:`wmr_exp.core.jit.scalar` (or ``numba.njit``).
"""

from __future__ import annotations

import math
import re
from collections import namedtuple
from dataclasses import dataclass, field, fields
from typing import Callable

from ..columns import COLUMNS, LOOP_COLUMNS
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
# a loop's own signals: at most MAX_SIGNALS, named like SIGNAL_NAME but for the RESERVED names
# (the series' columns; the MCAP messages' timestamp), units of at most MAX_UNIT characters
MAX_SIGNALS, MAX_UNIT = 32, 40
SIGNAL_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,39}\Z")
RESERVED = frozenset(COLUMNS) | {"timestamp"}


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


def _checked_signals(part: str, name: str, signals) -> tuple:
    """``signals`` as a tuple of (name, unit) pairs; ValueError saying what is wrong with it."""
    where = f"{part} loop {name!r}: signals"
    if isinstance(signals, (str, bytes)) or not isinstance(signals, (tuple, list)):
        raise ValueError(f"{where} = {signals!r}: must be a tuple of (name, unit) pairs")
    if len(signals) > MAX_SIGNALS:
        raise ValueError(f"{where}: {len(signals)} declared, at most {MAX_SIGNALS} allowed")
    out = []
    for item in signals:
        if not isinstance(item, (tuple, list)) or len(item) != 2:
            raise ValueError(f"{where}: {item!r} is not a (name, unit) pair, e.g. (\"d_obs_v\", \"m/s^2\")")
        sig, unit = item
        if not isinstance(sig, str) or not SIGNAL_NAME.match(sig):
            raise ValueError(f"{where}: name {sig!r} must be an identifier of letters, digits and _ "
                             f"(a letter first, at most 40 characters)")
        if sig in RESERVED:
            raise ValueError(f"{where}: name {sig!r} is a column of the series; a signal needs a name of "
                             f"its own (declare a shared column with columns=)"
                             if sig in COLUMNS else f"{where}: name {sig!r} is reserved")
        if not isinstance(unit, str) or not 0 < len(unit) <= MAX_UNIT or not unit.isprintable():
            raise ValueError(f"{where}: unit {unit!r} of {sig!r} must be a string of 1 to {MAX_UNIT} printable "
                             f"characters (\"1\" for a dimensionless signal)")
        if sig in (n for n, _ in out):
            raise ValueError(f"{where}: {sig!r} is declared twice")
        out.append((sig, unit))
    return tuple(out)


def pair_signals(outer, inner) -> tuple:
    """(part, name, unit) of the pair's own signals in the order of their rows after
    :data:`~wmr_exp.core.columns.COLUMNS`: the outer loop's, then the inner loop's.
    ValueError when both loops declare a signal of the same name."""
    both = set(n for n, _ in outer.signals) & set(n for n, _ in inner.signals)
    if both:
        raise ValueError(f"the outer loop {outer.name!r} and the inner loop {inner.name!r} both declare the "
                         f"signal {sorted(both)[0]!r}; a run's signals need distinct names")
    return tuple((lp.part, n, u) for lp in (outer, inner) for n, u in lp.signals)


def loop_outputs(outer, inner) -> dict:
    """What each loop of the pair logs, as a JSON-ready record: per part, the loop's ``name``
    and ``module``, the shared ``columns`` it fills (the other loop columns hold their
    defaults, :data:`~wmr_exp.core.columns.LOOP_COLUMNS`), its own ``signals``
    (``[{"name", "unit"}]``, columns of the series under those names) and its parameter
    dataclass's ``params`` as declared (:func:`wmr_exp.core.fields.declared`: unit, allowed
    values, default), which the report shows beside each gain."""
    from ..fields import declared

    return {lp.part: {"name": lp.name, "module": lp.module, "columns": list(lp.columns),
                      "signals": [{"name": n, "unit": u} for n, u in lp.signals],
                      "params": declared(lp.params)} for lp in (outer, inner)}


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
    signals: tuple = ()  # ((name, unit), ...): the loop's own logged outputs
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
        self.signals = _checked_signals(self.part, self.name, self.signals)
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


def _decorator(part, name, params, state, init, columns, signals):
    def register_step(fn):
        from .registry import register

        step = scalar(fn)
        register(Loop(part, name, params, step, tuple(state), init, tuple(columns), signals))
        return step
    return register_step


def outer_loop(name: str, params: type, *, state=(), init=None, signals=()):
    """Register the decorated function as the step of outer loop ``name`` (module docstring)."""
    return _decorator("outer", name, params, state, init, (), signals)


def inner_loop(name: str, params: type, *, state=(), init=None, columns=(), signals=()):
    """Register the decorated function as the step of inner loop ``name`` (module docstring)."""
    return _decorator("inner", name, params, state, init, columns, signals)
