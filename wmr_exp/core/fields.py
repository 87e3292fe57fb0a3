"""Config fields that carry their allowed range, read by :mod:`wmr_exp.experiment.config`."""

from dataclasses import field


def num(default, *, gt=None, ge=None, le=None, lt=None, unit="", optional=False, integer=False):
    """A numeric field: default, bounds (gt, ge, le, lt), unit, whether None or only ints are allowed."""
    return field(default=default, metadata=dict(gt=gt, ge=ge, le=le, lt=lt, unit=unit,
                                                optional=optional, integer=integer))


def choice(default, options):
    """A string field restricted to ``options``."""
    return field(default=default, metadata=dict(choices=tuple(options)))


def vector(default, length, *, ge=None, unit=""):
    """A list of ``length`` finite floats."""
    return field(default_factory=lambda: list(default), metadata=dict(length=length, ge=ge, unit=unit))
