"""Config fields that carry their allowed range, unit and search space, and the check of a
mapping against a dataclass of such fields: every mistake one :class:`ConfigError` line."""

import math
from dataclasses import MISSING, field, fields
from typing import Any

MAX_SHOWN = 80  # characters of a value an error message quotes

#: How ``scenario.scale`` changes a disturbance parameter (field metadata ``magnitude``):
#: ``linear`` v * s; ``inverse`` v / s (a limit: smaller is harsher); ``deviation``
#: 1 + (v - 1) s (a scale factor of a parameter), floored at ``MIN_FACTOR``; ``bound``
#: v * s capped at ``MAX_BOUND`` (a mismatch bound).
MAGNITUDES = ("linear", "inverse", "deviation", "bound")
MIN_FACTOR, MAX_BOUND = 0.05, 0.95

SCALES = ("log", "linear")  # of a search range (``search=``)


def num(default, *, gt=None, ge=None, le=None, lt=None, unit="", optional=False, integer=False, magnitude=None,
        search=None):
    """A numeric field: default, bounds (gt, ge, le, lt), unit, whether None or only ints are allowed,
    and how ``scenario.scale`` acts on it (``magnitude``: one of :data:`MAGNITUDES`, or None).

    ``search=(low, high, scale)`` (scale ``"log"`` or ``"linear"``) marks a tunable gain and
    its search range (``wmr_exp.experiment.tune``); a tuned value never leaves it."""
    assert magnitude in (None, *MAGNITUDES), magnitude
    if search is not None:
        low, high, scale = search
        if not (low < high and scale in SCALES and (scale == "linear" or low > 0)):
            raise ValueError(f"search={search!r}: need low < high, scale in {SCALES}, low > 0 for log")
    return field(default=default, metadata=dict(gt=gt, ge=ge, le=le, lt=lt, unit=unit, optional=optional,
                                                integer=integer, magnitude=magnitude, search=search))


def choice(default, options):
    """A string field restricted to ``options``."""
    return field(default=default, metadata=dict(choices=tuple(options)))


def vector(default, length, *, ge=None, unit=""):
    """A list of ``length`` finite floats."""
    return field(default_factory=lambda: list(default), metadata=dict(length=length, ge=ge, unit=unit))


def ranges(**default):
    """A disturbance part's distribution: parameter -> [low, high], drawn uniformly per seed
    when ``scenario.randomize`` is on (checked against each parameter's own bounds)."""
    return field(default_factory=lambda: {k: list(v) for k, v in default.items()}, metadata=dict(ranges=True))


def scale(meta: dict, value: float, s: float) -> float:
    """``value`` of a field with metadata ``meta`` under ``scenario.scale = s``."""
    kind = meta.get("magnitude")
    if kind is None or s == 1.0 or value is None:
        return value
    if kind == "linear":
        return value * s
    if kind == "inverse":
        return value / s
    if kind == "deviation":
        return max(MIN_FACTOR, 1.0 + (value - 1.0) * s)
    return min(MAX_BOUND, value * s)


def drawable(cls) -> list[str]:
    """Parameters of a part that a range may cover: its real-valued fields."""
    return [f.name for f in fields(cls) if "gt" in f.metadata and not f.metadata.get("integer")]


def allowed_text(meta) -> str:
    """The values a field's metadata allows, in words: ``> 0``, ``[0, 1)``, ``one of a, b``;
    with a tunable gain's search range (``search [1, 100], log``); ``""`` when unbounded."""
    if meta.get("choices"):
        return "one of " + ", ".join(map(str, meta["choices"]))
    lo = ("(", meta["gt"]) if meta.get("gt") is not None else ("[", meta.get("ge"))
    hi = (")", meta["lt"]) if meta.get("lt") is not None else ("]", meta.get("le"))
    if lo[1] is not None and hi[1] is not None:
        text = f"{lo[0]}{lo[1]:g}, {hi[1]:g}{hi[0]}"
    elif lo[1] is not None:
        text = f"{'>' if lo[0] == '(' else '≥'} {lo[1]:g}"
    elif hi[1] is not None:
        text = f"{'<' if hi[0] == ')' else '≤'} {hi[1]:g}"
    else:
        text = ""
    if meta.get("length"):
        text = f"{meta['length']} values" + (f", each {text}" if text else "")
    if meta.get("search"):
        low, high, scale = meta["search"]
        text += ("; " if text else "") + f"search [{low:g}, {high:g}], {scale}"
    return text


def declared(cls) -> list[dict]:
    """Each field of the parameter dataclass ``cls`` as its declaration states it: ``name``,
    ``unit`` (``""`` if none), ``allowed`` (:func:`allowed_text`) and ``default`` (None when
    it has no plain default), JSON-ready."""
    out = []
    for f in fields(cls):
        default = f.default if f.default is not MISSING else (
            f.default_factory() if f.default_factory is not MISSING else None)
        if not (default is None or isinstance(default, (bool, int, float, str, list))):
            default = None
        out.append({"name": f.name, "unit": str(f.metadata.get("unit", "") or ""),
                    "allowed": allowed_text(f.metadata), "default": default})
    return out


def excerpt(value: Any, limit: int = MAX_SHOWN) -> str:
    """``repr(value)`` on one line, cut to ``limit`` characters (an error never echoes a whole input)."""
    try:
        text = repr(value)
    except Exception:  # noqa: BLE001 - e.g. an int too long to print
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 1] + "…"


def shorten(text: Any, limit: int = 160) -> str:
    """``text`` on one line, cut to ``limit`` characters (for messages quoted inside an error)."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


class ConfigError(ValueError):
    """A bad config value: ``key``, ``value`` and what is ``allowed``."""

    def __init__(self, key: str, value: Any, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"config error: {key} = {excerpt(value)}: {allowed}")

    def __reduce__(self):  # picklable, so a launcher's worker can send it back
        return type(self), (self.key, self.value, self.allowed)


def _check_number(key, value, meta):
    if value is None:
        if meta.get("optional"):
            return None
        raise ConfigError(key, value, "a number is required")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(key, value, "must be a number")
    try:
        as_float = float(value)
    except OverflowError:
        raise ConfigError(key, value, f"a whole number of {len(str(abs(value))) if abs(value) < 10**4000 else 'over 4000'} "
                                      "digits: too large (must be finite)") from None
    if not math.isfinite(as_float):
        raise ConfigError(key, value, "must be finite")
    if meta.get("integer"):
        if float(value) != int(value):
            raise ConfigError(key, value, "must be a whole number")
        value = int(value)
    unit = f" ({meta['unit']})" if meta.get("unit") else ""
    for op, test, word in (("gt", lambda a, b: a > b, ">"), ("ge", lambda a, b: a >= b, ">="),
                           ("lt", lambda a, b: a < b, "<"), ("le", lambda a, b: a <= b, "<=")):
        bound = meta.get(op)
        if bound is not None and not test(value, bound):
            raise ConfigError(key, value, f"must be {word} {bound:g}{unit}")
    return value if meta.get("integer") else float(value)


def _check_ranges(cls, key, value) -> dict:
    """A part's ``ranges``: parameter -> [low, high], each end within the parameter's bounds."""
    if value is None:
        return {}
    allowed = drawable(cls)
    if not isinstance(value, dict):
        raise ConfigError(key, value, f"must be a mapping parameter -> [low, high] of {', '.join(allowed)}")
    out = {}
    known = {f.name: f for f in fields(cls)}
    for name, pair in value.items():
        if name not in allowed:
            raise ConfigError(f"{key}.{name}", pair, f"no range for this key; allowed: {', '.join(allowed)}")
        if not isinstance(pair, (list, tuple)) or len(pair) != 2:
            raise ConfigError(f"{key}.{name}", pair, "must be [low, high]")
        meta = {**known[name].metadata, "optional": False}
        lo, hi = (_check_number(f"{key}.{name}[{i}]", v, meta) for i, v in enumerate(pair))
        if lo > hi:
            raise ConfigError(f"{key}.{name}", pair, "must be [low, high] with low <= high")
        out[name] = [lo, hi]
    return out


def check_dataclass(cls, data, path: str):
    """Build ``cls`` from the mapping ``data``, checking keys, types and ranges."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(path, data, f"must be a mapping of {cls.__name__} keys")
    known = {f.name: f for f in fields(cls)}
    for key in data:
        if key not in known:
            allowed = ", ".join(known) or "(none)"
            raise ConfigError(f"{path}.{key}", data[key], f"unknown key; allowed keys in {path}: {allowed}")
    values = {}
    for name, f in known.items():
        key = f"{path}.{name}"
        if name not in data:
            continue
        value, meta = data[name], f.metadata
        if meta.get("boolean"):
            if not isinstance(value, bool):
                raise ConfigError(key, value, "must be true or false")
        elif meta.get("ranges"):
            value = _check_ranges(cls, key, value)
        elif "choices" in meta:
            if value not in meta["choices"]:
                raise ConfigError(key, value, f"allowed: {', '.join(meta['choices'])}")
        elif "length" in meta:
            if not isinstance(value, (list, tuple)) or len(value) != meta["length"]:
                raise ConfigError(key, value, f"must be a list of {meta['length']} numbers")
            value = [_check_number(f"{key}[{i}]", v, {"ge": meta.get("ge")}) for i, v in enumerate(value)]
        elif meta:
            value = _check_number(key, value, meta)
        values[name] = value
    return cls(**values)
