"""The Foxglove layout shipped with every run (beside ``run.mcap`` and inside it)."""

from __future__ import annotations

import copy
from typing import Any, Mapping

ROBOT_FRAME = "robot"


def _plot(title: str, topic: str, labels) -> dict[str, Any]:
    """A Plot panel of ``topic``'s fields against receive time, one ``(field, label)`` a line."""
    return {"title": title,
            "paths": [{"value": f"{topic}.{name}", "enabled": True, "timestampMethod": "receiveTime", "label": label}
                      for name, label in labels],
            "showLegend": True, "isSynced": True, "xAxisVal": "timestamp"}


_LAYOUT: dict[str, Any] = {
    "configById": {
        "3D!wmr3d": {
            "followTf": ROBOT_FRAME,
            "followMode": "follow-position",
            "scene": {},
            "transforms": {},
            "topics": {
                "/paths": {"visible": True},
                "/robot/pose": {"visible": True},
                "/reference/pose": {"visible": True},
            },
            "layers": {
                "grid": {
                    "visible": True,
                    "frameLocked": True,
                    "label": "Grid",
                    "instanceId": "grid",
                    "layerId": "foxglove.Grid",
                    "frameId": "world",
                    "size": 10,
                    "divisions": 10,
                    "lineWidth": 1,
                    "color": "#248eff",
                    "position": [0, 0, 0],
                    "rotation": [0, 0, 0],
                    "order": 1,
                }
            },
        },
        "Plot!wmrerrors": _plot("Tracking errors", "/errors", (("x_e", "x_e [m]"), ("y_e", "y_e [m]"),
                                                               ("theta_e", "theta_e [rad]"), ("e_pos", "|e_pos| [m]"))),
        "Plot!wmrtorque": _plot("Wheel torques", "/torque", (("tau_1", "tau_1 [N m]"), ("tau_2", "tau_2 [N m]"))),
        "Plot!wmradaptive": _plot("Adaptive gains", "/adaptive", [(f, f) for f in ("xi_0", "xi_1", "xi_2", "d_hat")]),
    },
    "globalVariables": {},
    "userNodes": {},
    "playbackConfig": {"speed": 1.0},
    "layout": {
        "first": "3D!wmr3d",
        "second": {
            "first": "Plot!wmrerrors",
            "second": {
                "first": "Plot!wmrtorque",
                "second": "Plot!wmradaptive",
                "direction": "column",
                "splitPercentage": 50,
            },
            "direction": "column",
            "splitPercentage": 34,
        },
        "direction": "row",
        "splitPercentage": 55,
    },
}


def foxglove_layout(loop_topics: Mapping[str, tuple] | None = None) -> dict[str, Any]:
    """A Foxglove layout for ``run.mcap`` files (a fresh copy, safe to modify).

    The classic Foxglove layout JSON ("Import layout from file"): ``configById`` /
    ``layout`` / ``globalVariables`` / ``userNodes`` / ``playbackConfig``.  A 3D panel rendered
    relative to the ``robot`` frame (``followTf``, ``followMode = "follow-position"``) showing
    ``/paths``, ``/robot/pose`` and ``/reference/pose``; Plot panels for ``/errors``,
    ``/torque`` and ``/adaptive`` against receive time (= MCAP log time = simulated time),
    and one a topic of ``loop_topics`` (:func:`.plain_topics.loop_topics`: the loops' own
    signals, labelled with their units) below ``/adaptive``.
    """
    layout = copy.deepcopy(_LAYOUT)
    leaf, panels = "Plot!wmradaptive", []
    for topic, (title, _description, fields) in (loop_topics or {}).items():
        panel = "Plot!wmr" + topic.strip("/").replace("/", "_")
        layout["configById"][panel] = _plot(f"{title.rpartition('.')[2]} ({topic})", topic,
                                            [(name, f"{name} [{unit}]") for name, unit in fields])
        panels.append(panel)
    for n, panel in enumerate(panels, start=1):  # below /adaptive, in equal rows
        leaf = {"first": leaf, "second": panel, "direction": "column", "splitPercentage": round(100 * n / (n + 1), 1)}
    layout["layout"]["second"]["second"]["second"] = leaf
    return layout
