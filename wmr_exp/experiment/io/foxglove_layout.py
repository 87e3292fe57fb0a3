"""The Foxglove layout shipped with every run (beside ``run.mcap`` and inside it)."""

from __future__ import annotations

import copy
from typing import Any, Mapping

ROBOT_FRAME = "robot"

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
        "Plot!wmrerrors": {
            "title": "Tracking errors",
            "paths": [
                {"value": "/errors.x_e", "enabled": True, "timestampMethod": "receiveTime", "label": "x_e [m]"},
                {"value": "/errors.y_e", "enabled": True, "timestampMethod": "receiveTime", "label": "y_e [m]"},
                {"value": "/errors.theta_e", "enabled": True, "timestampMethod": "receiveTime",
                 "label": "theta_e [rad]"},
                {"value": "/errors.e_pos", "enabled": True, "timestampMethod": "receiveTime", "label": "|e_pos| [m]"},
            ],
            "showLegend": True,
            "isSynced": True,
            "xAxisVal": "timestamp",
        },
        "Plot!wmrtorque": {
            "title": "Wheel torques",
            "paths": [
                {"value": "/torque.tau_1", "enabled": True, "timestampMethod": "receiveTime", "label": "tau_1 [N m]"},
                {"value": "/torque.tau_2", "enabled": True, "timestampMethod": "receiveTime", "label": "tau_2 [N m]"},
            ],
            "showLegend": True,
            "isSynced": True,
            "xAxisVal": "timestamp",
        },
        "Plot!wmradaptive": {
            "title": "Adaptive gains",
            "paths": [
                {"value": "/adaptive.xi_0", "enabled": True, "timestampMethod": "receiveTime", "label": "xi_0"},
                {"value": "/adaptive.xi_1", "enabled": True, "timestampMethod": "receiveTime", "label": "xi_1"},
                {"value": "/adaptive.xi_2", "enabled": True, "timestampMethod": "receiveTime", "label": "xi_2"},
                {"value": "/adaptive.d_hat", "enabled": True, "timestampMethod": "receiveTime", "label": "d_hat"},
            ],
            "showLegend": True,
            "isSynced": True,
            "xAxisVal": "timestamp",
        },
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
        layout["configById"][panel] = {
            "title": f"{title.rpartition('.')[2]} ({topic})",
            "paths": [{"value": f"{topic}.{name}", "enabled": True, "timestampMethod": "receiveTime",
                       "label": f"{name} [{unit}]"} for name, unit in fields],
            "showLegend": True, "isSynced": True, "xAxisVal": "timestamp"}
        panels.append(panel)
    for n, panel in enumerate(panels, start=1):  # below /adaptive, in equal rows
        leaf = {"first": leaf, "second": panel, "direction": "column", "splitPercentage": round(100 * n / (n + 1), 1)}
    layout["layout"]["second"]["second"]["second"] = leaf
    return layout
