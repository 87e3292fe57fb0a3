"""Translation dependence found in the data (issue 21, point 7; SPEC §5).

A frame offset moves the whole task in the world frame: a translation-invariant controller gives the
same errors, torques and metrics at every offset. When a sweep has an offset axis (a scenario key
``...offset_x`` or ``...offset_y`` with at least two values), each controller's runs are compared with
its runs at the smallest offset, per combination of the other scenario keys and seed: its numbers are
"the same" when its tracking metrics and effort (COMPARE) agree to SAME_REL (relative) and the status is the
same (chatter_rms is left out: the chattering of a sign law depends on round-off, which an offset changes,
and moves by ~1 % even for a law that is invariant in exact arithmetic). A
controller whose numbers change while others' stay the same is not translation invariant; the finding
names the first offset where its numbers move, by how much, and where it fails. For the paper's laws
the term is named: d̂ = ξ̂₀ + ξ̂₁‖q‖ + ξ̂₂‖q̇‖² uses ‖q‖, the posture's distance from the world origin.
"""

from __future__ import annotations

import math


from .evidence import FAILED, Evidence, uses_posture

SAME_REL = 1e-6
COMPARE = ("iae_pos_post", "peak_err_post", "control_effort")


def _fmt(x, d=3):
    from .content import fmt

    return fmt(x, d)


def offset_keys(ev: Evidence) -> list[str]:
    out = []
    for k in ev.sweep.scenario_keys:
        if k.split(".")[-1] in ("offset_x", "offset_y"):
            try:
                vals = {float(v) for v in ev.df[k].dropna().unique()}
            except ValueError:
                continue
            if len(vals) >= 2:
                out.append(k)
    return out


def _adaptive(ev: Evidence, c: str) -> bool:
    """The paper's law, its dead zone or a repair whose d̂ uses the world posture q."""
    return uses_posture(((ev.configs.get(c) or {}).get("controller") or {}).get("inner") or {})


def dependence(ev: Evidence, key: str) -> dict[str, dict]:
    """controller -> {"moves": [(offset, group, worst relative change, metric)], "fails": [(offset, status, t)],
    "same": bool, "compared": int}."""
    df = ev.df[ev.df["status"] != "failed"].copy()
    df["_off"] = df[key].astype(float)
    others = [k for k in ev.sweep.scenario_keys if k != key]
    df["_group"] = [", ".join(f"{k.split('.')[-1]}={v}" for k, v in zip(others, vals))
                    for vals in zip(*(df[k] for k in others))] if others else ""
    cols = [m for m in COMPARE if m in df]
    out = {}
    for c, g in df.groupby("controller_label", sort=False):
        info = {"moves": [], "fails": [], "same": True, "compared": 0}
        for (grp, seed), h in g.groupby(["_group", "seed"], sort=False, dropna=False):
            h = h.sort_values("_off", key=lambda s: s.abs())
            base = h.iloc[0]
            for _, r in h.iloc[1:].iterrows():
                info["compared"] += 1
                if r["status"] != base["status"]:
                    info["same"] = False
                    if r["status"] in FAILED:
                        info["fails"].append((r["_off"], r["status"], float(r.get("t_fail", math.nan)), grp))
                    continue
                worst, which = 0.0, ""
                for m in cols:
                    a, b = float(base[m]), float(r[m])
                    if a == b or (math.isnan(a) and math.isnan(b)):
                        continue
                    rel = abs(b - a) / max(abs(a), 1e-300)   # relative to its value at the smallest offset
                    if rel > worst:
                        worst, which = rel, m
                if worst > SAME_REL:
                    info["same"] = False
                    info["moves"].append((r["_off"], grp, worst, which))
        out[c] = info
    return out


def translation_finding(ev: Evidence):
    from .findings import Finding, _list

    keys = offset_keys(ev)
    if not keys:
        return None
    items = []
    for key in keys:
        dep = dependence(ev, key)
        same = [c for c in ev.sweep.controllers if c in dep and dep[c]["same"] and dep[c]["compared"]]
        moved = [c for c in ev.sweep.controllers if c in dep and not dep[c]["same"]]
        axis = key.split(".")[-1]
        for c in moved:
            d = dep[c]
            parts = []
            if d["moves"]:
                first = min(d["moves"], key=lambda m: abs(m[0]))
                big = max(d["moves"], key=lambda m: m[2])
                parts.append(f"its metrics move from {axis} = {_fmt(first[0])} m on ({first[3]} by "
                             f"{_fmt(100 * first[2], 2)} %; up to {_fmt(100 * big[2], 2)} % at {_fmt(big[0])} m)")
            if d["fails"]:
                first: dict[str, tuple] = {}
                for f in sorted(d["fails"], key=lambda x: abs(x[0])):
                    first.setdefault(f[3], f)
                parts.append("it " + "; ".join(
                    f"{f[1]} from {axis} = {_fmt(f[0])} m" + (f" on {g.split('=')[-1]}" if g else "")
                    + f" (t = {_fmt(f[2], 4)} s)" for g, f in first.items()))
            text = f"{c} is not translation invariant: " + "; ".join(parts)
            if same:
                text += (f", while {_list(same)} give{'s' if len(same) == 1 else ''} the same numbers at every offset "
                         f"(to {SAME_REL:g})")
            if _adaptive(ev, c):
                text += (". The term: d̂ = ξ̂₀ + ξ̂₁‖q‖ + ξ̂₂‖q̇‖² in (23) uses ‖q‖, the posture's distance from the "
                         "world origin, which the offset changes (SPEC §5)")
            items.append(text + ".")
        if same and not moved:
            items.append(f"Every controller gives the same numbers at every {axis} (to {SAME_REL:g}): translation "
                         "invariant here.")
    if not items:
        return None
    return Finding("translation", "Translation invariance (frame offset)",
                   "Each controller's runs against its runs at the smallest offset, per trajectory and seed.", items)
