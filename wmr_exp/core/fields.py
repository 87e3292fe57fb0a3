"""Config fields that carry their allowed range, read by :mod:`wmr_exp.experiment.config`."""

from dataclasses import field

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


def ranges():
    """A disturbance part's distribution: parameter -> [low, high], drawn uniformly per seed
    when ``scenario.randomize`` is on (checked against each parameter's own bounds)."""
    return field(default_factory=dict, metadata=dict(ranges=True))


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
