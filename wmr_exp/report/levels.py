"""A stress level in physical units (issue 21, point 8): what ``scenario.scale = s`` means for each
disturbance part of a scenario, as the runs applied it.

Magnitudes that scale linearly (a force, a torque, a noise's std, a payload) are the config's value
times s, a torque limit is divided by it (:func:`wmr_exp.core.fields.scale`, the rule the runs use);
a parameter mismatch's true m, I, r are those the runs recorded (``drawn_param_mismatch_*_scale``),
e.g. ``param_mismatch`` at 16× is a true wheel radius of 0.40 r.
"""

from __future__ import annotations

import math
from dataclasses import fields

import pandas as pd

UNITS = {"N m": "N·m", "N, N m": "N, N·m", "kg m^2": "kg·m²", "N s/m": "N·s/m", "N m s": "N·m·s"}


def _fmt(x, d=3):
    from .content import fmt

    return fmt(x, d)


def part_text(kind: str, part: dict, s: float, drawn: dict[str, float], limit: int = 3) -> str:
    """'A = 16 N, N·m' / 'true m × 1.6, I × 1.6, r × 0.40' for one part at scale s."""
    from ..core.disturbances import DISTURBANCES
    from ..core.fields import scale

    cls = DISTURBANCES.get(kind)
    if cls is None:
        return ""
    if kind == "param_mismatch":
        got = [f"{k} × {_fmt(drawn[k], 3)}" for k in ("m", "I", "r") if k in drawn and math.isfinite(drawn[k])]
        return ("true " + ", ".join(got)) if got else ""
    out = []
    for f in fields(cls):
        kind_m = f.metadata.get("magnitude")
        if kind_m not in ("linear", "inverse"):
            continue
        v = part.get(f.name, f.default)
        try:
            v = float(v)
        except (TypeError, ValueError):
            continue
        if v == 0:
            continue
        unit = UNITS.get(f.metadata.get("unit", ""), f.metadata.get("unit", ""))
        out.append(f"{f.name} = {_fmt(scale(f.metadata, v, s))}" + (f" {unit}" if unit else ""))
    return ", ".join(out[:limit]) + (", …" if len(out) > limit else "")


def level_text(cfg: dict, rows: pd.DataFrame) -> str:
    """The applied magnitudes of one scenario (its resolved config and its runs' drawn_* columns)."""
    s = (cfg.get("scenario") or {}).get("scale", 1.0)
    try:
        s = float(s)
    except (TypeError, ValueError):
        s = 1.0
    parts = []
    for name, part in (cfg.get("disturbance") or {}).items():
        if not isinstance(part, dict):
            continue
        kind = str(part.get("kind", name))
        drawn = {}
        for k in ("m", "I", "r"):
            col = f"drawn_{name}_{k}_scale"
            if col in rows:
                v = pd.to_numeric(rows[col], errors="coerce").dropna()
                if len(v):
                    drawn[k] = float(v.median())
        text = part_text(kind, part, s, drawn, 3 if len(cfg.get("disturbance") or {}) == 1 else 2)
        if text:
            parts.append(text if len(cfg.get("disturbance") or {}) == 1 else f"{kind}: {text}")
    return "; ".join(parts)
