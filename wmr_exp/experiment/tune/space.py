"""The search space of a controller: the gains its loops' dataclasses mark with ``search=``."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from ...core.controllers.registry import LoopError, find
from ..config import ConfigError


@dataclass(frozen=True)
class Gain:
    """One tunable gain: its config key, range, scale, unit and the dataclass default."""

    key: str
    low: float
    high: float
    scale: str
    unit: str
    default: float

    def contains(self, value: float) -> bool:
        slack = 1e-12 * max(abs(self.low), abs(self.high))
        return isinstance(value, (int, float)) and math.isfinite(value) and \
            self.low - slack <= value <= self.high + slack


def loop_gains(part: str, kind: str, module: str | None = None) -> list[Gain]:
    """Every gain of the ``part`` ("outer"/"inner") loop ``kind`` that declares a search range
    (a loop of one's own, from ``module``, too)."""
    try:
        cls = find(part, kind, module).params
    except LoopError as exc:
        raise ConfigError(f"controller.{part}.{exc.key}", exc.value, exc.allowed) from None
    out = []
    for f in fields(cls):
        search = f.metadata.get("search")
        if search:
            low, high, scale = search
            out.append(Gain(f"controller.{part}.{f.name}", float(low), float(high), scale,
                            f.metadata.get("unit", ""), f.default))
    return out


def search_space(cfg: dict) -> dict[str, Gain]:
    """The gains tuned for the composed config ``cfg``: the searchable gains of the loops
    ``tune.parts`` names (the inner loop by default: every preset built on (15) keeps the
    paper's outer gains; a preset whose outer loop is its own says ``[outer, inner]``), minus
    ``tune.fixed`` (structural choices a preset keeps, e.g. no boundary layer)."""
    ctrl, tune = cfg.get("controller") or {}, cfg.get("tune") or {}
    parts = tune.get("parts") or ["inner"]
    if not isinstance(parts, list) or not parts or set(parts) - {"outer", "inner"}:
        raise ConfigError("tune.parts", parts, "must be a list of outer, inner")
    gains = {}
    for part in parts:
        node = ctrl.get(part) or {}
        gains.update({g.key: g for g in loop_gains(part, node.get("kind"), node.get("module"))})
    fixed = tune.get("fixed") or []
    for key in fixed:
        if key not in gains:
            raise ConfigError("tune.fixed", key, f"not a tuned gain of this controller (tune.parts {parts}); "
                                                 f"allowed: {', '.join(gains) or '(none)'}")
        del gains[key]
    if not gains:
        raise ConfigError("tune.parts", parts, f"leaves nothing to tune (tune.fixed {list(fixed)}); the "
                                               "loops declare their gains with num(..., search=(low, high, scale))")
    return gains


def value_at(cfg: dict, key: str):
    node = cfg
    for part in key.split("."):
        node = node.get(part) if isinstance(node, dict) else None
    return node


def check_inside(cfg: dict, space: dict[str, Gain]) -> None:
    """Raise ConfigError when a tuned gain of ``cfg`` lies outside its declared range."""
    for key, g in space.items():
        value = value_at(cfg, key)
        if not g.contains(value):
            raise ConfigError(key, value, f"outside its search range [{g.low:g}, {g.high:g}] ({g.scale}) "
                                          f"declared by the loop's parameters; a tuned run may not leave it")
