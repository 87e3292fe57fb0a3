"""The plain (``wmr_exp.*``) topics of a run's MCAP: their fields, units and JSON schemas.

``PLAIN_TOPICS`` are the topics any run may write; :func:`loop_topics` adds one topic per
loop that declares signals of its own (:mod:`wmr_exp.core.controllers.loop`):
``/loop/outer`` and ``/loop/inner``, schema ``wmr_exp.LoopSignals.<loop name>``, a field per
declared signal, its unit in the field's description. Every topic is described as
``topic -> (schema title, description, ((field, unit), ...))``.
"""

from __future__ import annotations

import copy
import functools
import json
from typing import Any, Mapping

LOOP_TOPIC = "/loop/{part}"
LOOP_SCHEMA = "wmr_exp.LoopSignals.{name}"

PLAIN_TOPICS: dict[str, tuple[str, str, tuple[tuple[str, str], ...]]] = {
    "/errors": (
        "wmr_exp.Errors",
        "Tracking errors in the robot frame and the position error norm",
        (("x_e", "m"), ("y_e", "m"), ("theta_e", "rad"), ("e_pos", "m, hypot(x_e, y_e)")),
    ),
    "/velocity": (
        "wmr_exp.Velocity",
        "Actual (v, omega) and commanded (v_c, omega_c) velocities",
        (("v", "m/s"), ("omega", "rad/s"), ("v_c", "m/s"), ("omega_c", "rad/s")),
    ),
    "/torque": (
        "wmr_exp.Torque",
        "Wheel torques applied by the controller",
        (("tau_1", "N m"), ("tau_2", "N m")),
    ),
    "/sliding": (
        "wmr_exp.Sliding",
        "Sliding variables of the sliding-mode controller",
        (("s_1", "sliding variable 1"), ("s_2", "sliding variable 2")),
    ),
    "/adaptive": (
        "wmr_exp.Adaptive",
        "Adaptive gains and disturbance-bound estimate",
        (("xi_0", "adaptive gain"), ("xi_1", "adaptive gain"), ("xi_2", "adaptive gain"),
         ("d_hat", "disturbance estimate")),
    ),
    "/disturbance": (
        "wmr_exp.Disturbance",
        "Disturbance applied to the plant",
        (("d_1", "N (force)"), ("d_2", "N m (torque)")),
    ),
}

_TIME_SCHEMA = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
    },
    "required": ["sec", "nsec"],
    "description": "Simulated time of the sample (same as the MCAP log time)",
}


def loop_topics(loops: Mapping[str, Mapping] | None) -> dict[str, tuple[str, str, tuple[tuple[str, str], ...]]]:
    """The topics of the loops' own signals, from the record of
    :func:`wmr_exp.core.controllers.loop.loop_outputs` (``{}`` for loops without signals)."""
    out = {}
    for part in ("outer", "inner"):
        rec = (loops or {}).get(part) or {}
        fields = tuple((s["name"], s["unit"]) for s in rec.get("signals") or ())
        if fields:
            out[LOOP_TOPIC.format(part=part)] = (
                LOOP_SCHEMA.format(name=rec["name"]),
                f"Signals of the {part} loop {rec['name']!r} ({rec.get('module', '')}), as its step declares them",
                fields)
    return out


def plain_topic_schema(topic: str, spec: tuple | None = None) -> dict[str, Any]:
    """JSON Schema (a dict) of a plain topic: one of ``PLAIN_TOPICS``, or ``spec`` (an entry of
    :func:`loop_topics`)."""
    title, description, fields = spec if spec is not None else PLAIN_TOPICS[topic]
    props: dict[str, Any] = {
        "timestamp": copy.deepcopy(_TIME_SCHEMA),
        "t": {"type": "number", "description": "Simulated time [s]"},
    }
    for name, unit in fields:
        props[name] = {"type": ["number", "null"], "description": f"{name} [{unit}]; null if not finite"}
    return {
        "$schema": "http://json-schema.org/draft-07/schema#",
        "title": title,
        "description": description,
        "type": "object",
        "properties": props,
        "required": ["timestamp", "t", *[n for n, _ in fields]],
    }


# the same bytes every run: made once a process (a run's MCAP costs ~1/3 less)
@functools.lru_cache(maxsize=None)
def plain_schema_record(topic: str, spec: tuple) -> tuple[str, bytes]:
    """(title, JSON bytes) of :func:`plain_topic_schema` as the MCAP writer stores it."""
    sch = plain_topic_schema(topic, spec)
    return sch["title"], json.dumps(sch, indent=2).encode()
