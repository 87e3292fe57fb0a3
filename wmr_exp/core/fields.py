"""Config fields that carry their allowed range, read by :mod:`wmr_exp.experiment.config`."""

from dataclasses import field


SCALES = ("log", "linear")


def num(default, *, gt=None, ge=None, le=None, lt=None, unit="", optional=False, integer=False, search=None):
    """A numeric field: default, bounds (gt, ge, le, lt), unit, whether None or only ints are allowed.

    ``search=(low, high, scale)`` (scale ``"log"`` or ``"linear"``) marks a tunable gain and
    its search range (``wmr_exp.experiment.tune``); a tuned value never leaves it."""
    if search is not None:
        low, high, scale = search
        if not (low < high and scale in SCALES and (scale == "linear" or low > 0)):
            raise ValueError(f"search={search!r}: need low < high, scale in {SCALES}, low > 0 for log")
    return field(default=default, metadata=dict(gt=gt, ge=ge, le=le, lt=lt, unit=unit,
                                                optional=optional, integer=integer, search=search))


def choice(default, options):
    """A string field restricted to ``options``."""
    return field(default=default, metadata=dict(choices=tuple(options)))


def vector(default, length, *, ge=None, unit=""):
    """A list of ``length`` finite floats."""
    return field(default_factory=lambda: list(default), metadata=dict(length=length, ge=ge, unit=unit))
