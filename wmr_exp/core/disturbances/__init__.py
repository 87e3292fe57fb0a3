"""Disturbances and uncertainties (SPEC §5): seeded, composable parts, one file a kind.

A run's disturbance is a mapping ``name -> part``; every part modifies a shared
:class:`Scenario` (the arrays the engine reads), each from its own random stream. A kind is
a dataclass in a module of this package registered with :func:`disturbance`; its config node
(``disturbance=KIND``) is generated from the dataclass (:func:`config_node`).
"""

import importlib
import pkgutil

from .base import DISTURBANCES, DRAW_STREAM, Part, Scenario, apply_disturbances, config_node, disturbance, drawable, \
    instance, part_rng

for _info in pkgutil.iter_modules(__path__):
    if _info.name != "base":
        importlib.import_module(f"{__name__}.{_info.name}")

__all__ = ["DISTURBANCES", "DRAW_STREAM", "Part", "Scenario", "apply_disturbances", "config_node", "disturbance",
           "drawable", "instance", "part_rng"]
