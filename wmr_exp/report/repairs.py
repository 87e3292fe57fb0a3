"""The repairs of (22)/(23) on page 1 (issue 24): per repair, what its ladder, the control period, the frame
offset and the sweep's scenarios show, and its chattering and effort against ``paper_deadzone`` and ``no_adapt``.

A repair is a controller whose inner loop is an ASMC variant other than the paper's (``asmc_*``,
:func:`.evidence.is_asmc`). Everything is read from ``metrics.parquet``:

* its ladder: the runs of the preset that set a ``controller.inner.<p>`` key (pipelines/repair.yaml's
  ``grids:``), per condition (the other scenario keys, e.g. with and without noise). A setting *holds* when
  none of its runs diverged or was lost within the horizon. The ladder's boundary is the weakest setting from
  which every stronger one holds: ``from`` (a larger value holds, as σₐ, σₑ, φ_b) or ``up to`` (a smaller
  one, as ξ_max), read from the data, with the median ``peak_torque_post`` and ``chatter_rms`` it costs there;
* the control period and the frame offset: the preset's own runs along ``sim.dt`` and ``scenario.offset_x``
  (the first level that fails, and translation invariance by :func:`.translation.dependence`);
* the sweep's scenarios: how many of the preset's runs at the smallest offset fail, and where;
* chattering and effort: over the (scenario, seed) blocks in which both the repair and the baseline ran to the
  horizon, the repair's median and the median of its per-block ratio to the baseline's.

A peak torque above the control authority τ_a (``scenario.tau_authority``, N·m per wheel) is said to be so: a
repair that holds only there holds at a torque the robot's motors are not assumed to have.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .evidence import ASMC, FAILED, REPAIRS, Evidence, fail_text, failures, is_asmc

LADDER_PREFIX = "controller.inner."
BASELINES = ("paper_deadzone", "no_adapt")
VERSUS = ("chatter_rms", "control_effort", "peak_torque_post")
SYMBOLS = {"sigma_a": ("σₐ", "1/s"), "sigma_e": ("σₑ", ""), "xi_max": ("ξ_max", ""), "phi_b": ("φ_b", "m/s, rad/s")}


def _fmt(x, d=3):
    """3 significant digits, without an exponent between 1 and 10⁶ (1670, not 1.67e+03)."""
    from .content import fmt

    try:
        if 1e3 <= abs(float(x)) < 1e6:
            return f"{float(x):.0f}"
    except (TypeError, ValueError):
        pass
    return fmt(x, d)


@dataclass
class Setting:
    """One value of a ladder in one condition: its runs, how many failed, when, and the cost medians."""

    value: float
    n: int
    bad: int
    t_fail: list[float]
    torque: float      # median peak_torque_post (N·m)
    chatter: float     # median chatter_rms (N·m)


@dataclass
class Ladder:
    """A repair's ladder of ``key`` in one ``condition``; ``side`` 'from', 'up to', 'all', 'none' or 'mixed' and
    the boundary setting (None for 'none' and 'mixed')."""

    key: str
    condition: str
    settings: list[Setting]
    side: str = "none"
    boundary: Setting | None = None
    scenario: str = ""                # the condition's scenario, when it is one
    context: str = ""                 # how the paper's law and the baselines fare there


@dataclass
class Repair:
    preset: str
    kind: str
    label: str                          # the preset's own runs (no ladder key set)
    ladders: list[Ladder] = field(default_factory=list)
    cells: dict[str, str] = field(default_factory=dict)   # column -> text
    finding: str = ""


def preset_of(df: pd.DataFrame) -> pd.Series:
    """The preset each run ran (its ``controller`` override, else its controller's name)."""
    col = "controller" if "controller" in df else "controller_name" if "controller_name" in df else "controller_label"
    return df[col].astype(str)


def symbol(key: str) -> tuple[str, str]:
    """(the paper's symbol, unit) of a ladder key."""
    leaf = key.split(".")[-1]
    return SYMBOLS.get(leaf, (leaf, ""))


def boundary(settings: list[Setting]) -> tuple[str, Setting | None]:
    """('from', s): s and every larger value hold, a smaller one fails; ('up to', s) the mirror; 'all', 'none'
    or 'mixed' (no such boundary)."""
    ok = [s.bad == 0 for s in settings]
    if all(ok):
        return "all", settings[0]
    if not any(ok):
        return "none", None
    if ok[-1]:
        i = len(ok) - 1
        while i > 0 and ok[i - 1]:
            i -= 1
        return ("from", settings[i]) if not any(ok[:i]) else ("mixed", None)
    if ok[0]:
        i = 0
        while i < len(ok) - 1 and ok[i + 1]:
            i += 1
        return ("up to", settings[i]) if not any(ok[i + 1:]) else ("mixed", None)
    return "mixed", None


def _median(rows: pd.DataFrame, col: str) -> float:
    return float(pd.to_numeric(rows[col], errors="coerce").median()) if col in rows and len(rows) else math.nan


def ladders(ev: Evidence, rows: pd.DataFrame, keys: list[str]) -> list[Ladder]:
    """One :class:`Ladder` per ladder key the preset's ``rows`` set and per condition (the scenario keys that vary
    among those rows)."""
    out = []
    for key in keys:
        mine = rows[rows[key] != "?"]
        if mine[key].nunique() < 2:
            continue
        varying = [k for k in ev.sweep.scenario_keys if mine[k].nunique() > 1]
        for cond, g in mine.groupby([mine[k] for k in varying] if varying else [[""] * len(mine)], sort=False):
            cond = cond if isinstance(cond, tuple) else (cond,)
            label = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in zip(varying, cond))
            settings = []
            for v, h in sorted(g.groupby(key), key=lambda kv: float(kv[0])):
                bad = h[h["status"].isin(FAILED)]
                ok = h[~h["status"].isin(FAILED)]
                settings.append(Setting(float(v), len(h), len(bad), sorted(bad["t_fail"].astype(float)),
                                        _median(ok, "peak_torque_post"), _median(ok, "chatter_rms")))
            lad = Ladder(key, label, settings, scenario=g["scenario"].iloc[0] if g["scenario"].nunique() == 1 else "")
            lad.side, lad.boundary = boundary(settings)
            out.append(lad)
    return out


def tau_authority(ev: Evidence) -> float:
    """The smallest ``scenario.tau_authority`` of the sweep's scenarios (N·m per wheel), nan without one."""
    vals = [float((c.get("scenario") or {}).get("tau_authority", math.nan)) for c in ev.scenario_cfgs.values()]
    vals = [v for v in vals if math.isfinite(v)]
    return min(vals) if vals else math.nan


def torque_text(x: float, tau_a: float) -> str:
    """'27.9 N·m (14× τ_a = 2 N·m)': the multiple of the control authority when above it."""
    text = f"{_fmt(x)} N·m"
    if math.isfinite(tau_a) and x > tau_a:
        text += f" ({_fmt(x / tau_a)}× τ_a = {_fmt(tau_a)} N·m)"
    return text


def holding(lad: Ladder) -> list[Setting]:
    """The settings of the ladder's holding side (from its boundary on), or every one that holds."""
    if lad.side == "from":
        return [x for x in lad.settings if x.value >= lad.boundary.value]
    if lad.side == "up to":
        return [x for x in lad.settings if x.value <= lad.boundary.value]
    return [x for x in lad.settings if not x.bad]


def cheapest(lad: Ladder) -> Setting | None:
    held = [x for x in holding(lad) if math.isfinite(x.torque)]
    return min(held, key=lambda x: x.torque) if held else None


def ladder_text(lad: Ladder, tau_a: float, short: bool = False) -> str:
    """What the ladder shows in one condition (``short``: page 1's statement, without the baselines there)."""
    sym, unit = symbol(lad.key)
    u = f" {unit}" if unit else ""
    where = " ".join(x for x in (lad.condition, f"({lad.context})" if lad.context and not short else "") if x)
    where += ": " if where else ""
    b, c = lad.boundary, cheapest(lad)
    chatter = f", chatter_rms {_fmt(b.chatter) if b else '–'} N·m"
    if lad.side in ("from", "up to"):
        word = "up" if lad.side == "from" else "down"
        text = (f"{where}holds from {sym} = {_fmt(b.value)}{u} {word}, at a peak torque of "
                f"{torque_text(b.torque, tau_a)}{chatter}")
    elif lad.side == "all":
        text = f"{where}every {sym} from {_fmt(lad.settings[0].value)} to {_fmt(lad.settings[-1].value)}{u} holds"
    elif lad.side == "none":
        times = [t for x in lad.settings for t in x.t_fail if math.isfinite(t)]
        span = f": it fails at t = {_fmt(min(times))}–{_fmt(max(times))} s" if times else ""
        later = f", later the {'larger' if _later(lad) > 0 else 'smaller'} {sym}" if _later(lad) else ""
        return (f"{where}no {sym} in {_fmt(lad.settings[0].value)}–{_fmt(lad.settings[-1].value)}{u} holds{span}"
                f"{later}" + (": it only delays the divergence" if _later(lad) else ""))
    else:
        text = f"{where}holds at {sym} = " + ", ".join(_fmt(x.value) for x in holding(lad)) + f"{u} only (not monotone)"
    if c is not None and c is not b:
        text += f"; the least torque at {sym} = {_fmt(c.value)}{u}: {torque_text(c.torque, tau_a)}"
    if c is not None and math.isfinite(tau_a) and c.torque > tau_a:
        text += ": it holds only at a torque beyond the control authority"
    return text


def status_text(rows: pd.DataFrame, name: str) -> str:
    """'paper diverges at t = 33 s' / 'no_adapt holds' for ``name``'s runs in ``rows``."""
    if not len(rows):
        return ""
    bad = rows[rows["status"].isin(FAILED)]
    if not len(bad):
        return f"{name} holds at {_fmt(_median(rows, 'peak_torque_post'))} N·m"
    t = bad["t_fail"].astype(float)
    when = _fmt(t.min()) if t.min() == t.max() else f"{_fmt(t.min())}–{_fmt(t.max())}"
    return f"{name} {'diverges' if (bad['status'] == 'diverged').all() else 'fails'} at t = {when} s" + (
        f" ({len(bad)} of {len(rows)})" if len(rows) > 1 else "")


def context(df: pd.DataFrame, lad: Ladder, others: dict[str, str]) -> str:
    """How the baselines (label by name) fare in the ladder's scenario."""
    if not lad.scenario:
        return ""
    at = df[df["scenario"] == lad.scenario]
    return ", ".join(t for t in (status_text(at[at["controller_label"] == lb], n) for n, lb in others.items()) if t)


def _later(lad: Ladder) -> int:
    """+1 when the first failure comes later at every larger setting, -1 at every smaller one, else 0."""
    t = [min(x.t_fail) for x in lad.settings if x.t_fail]
    if len(t) < 2:
        return 0
    if all(b >= a for a, b in zip(t, t[1:])) and t[-1] > t[0]:
        return 1
    if all(b <= a for a, b in zip(t, t[1:])) and t[-1] < t[0]:
        return -1
    return 0


def _key(ev: Evidence, leaf: str) -> str | None:
    return next((k for k in ev.sweep.scenario_keys if k.split(".")[-1] == leaf), None)


def axis_text(ev: Evidence, rows: pd.DataFrame, key: str, unit: str, scale: float = 1.0) -> str:
    """Along scenario ``key``, per group of the other keys: where the preset's runs first fail, or that they hold."""
    others = [k for k in ev.sweep.scenario_keys if k != key and rows[k].nunique() > 1]
    parts = []
    for grp, g in rows.groupby([rows[k] for k in others] if others else [[""] * len(rows)], sort=False):
        if g[key].nunique() < 2:
            continue
        grp = grp if isinstance(grp, tuple) else (grp,)
        name = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in zip(others, grp))
        lv = g.assign(_v=g[key].astype(float)).sort_values("_v", key=lambda x: -x.abs() if scale != 1 else x.abs())
        bad = lv[lv["status"].isin(FAILED)]
        good = lv[~lv["status"].isin(FAILED)]

        def levels(h, times=False):
            out = []
            for v, hh in h.groupby("_v", sort=False):
                t = hh["t_fail"].astype(float)
                when = _fmt(t.min()) if t.min() == t.max() else f"{_fmt(t.min())}–{_fmt(t.max())}"
                n = f", {len(hh)} of {int((lv['_v'] == v).sum())}" if len(lv[lv["_v"] == v]) > 1 else ""
                out.append(f"{_fmt(scale * v)}" + (f" (t = {when} s{n})" if times else ""))
            return " / ".join(out) + f" {unit}" if not times else ", ".join(f"{x.split(' (')[0]} {unit} ("
                                                                            f"{x.split(' (')[1]}" for x in out)

        if not len(bad):
            text = f"holds at {levels(lv)}"
        else:
            text = (f"{'diverges' if (bad['status'] == 'diverged').all() else 'fails'} at {levels(bad, True)}"
                    + (f", holds at {levels(good)}" if len(good) else ""))
        parts.append((f"{name}: " if name else "") + text)
    return "; ".join(parts)


def versus(df: pd.DataFrame, label: str, others: dict[str, str]) -> str:
    """The repair's chattering and effort, and the median per-block ratio to each baseline's (``df``: the runs)."""
    df = df[df["status"] == "ok"]
    mine = df[df["controller_label"] == label].set_index(["scenario", "seed"])
    parts = []
    for m in VERSUS:
        unit = {"control_effort": "N²·m²·s"}.get(m, "N·m")
        ratios = []
        for name, other in others.items():
            theirs = df[df["controller_label"] == other].set_index(["scenario", "seed"])
            both = mine.index.intersection(theirs.index)
            if not len(both):
                continue
            r = (pd.to_numeric(mine.loc[both, m], errors="coerce")
                 / pd.to_numeric(theirs.loc[both, m], errors="coerce")).replace([np.inf, -np.inf], np.nan).dropna()
            if len(r):
                ratios.append(f"×{_fmt(float(r.median()), 3)} {name}'s")
        if len(mine):
            parts.append(f"{m} {_fmt(_median(mine, m))} {unit}" + (f" ({', '.join(ratios)})" if ratios else ""))
    return "; ".join(parts)


def invariance(deps: dict[str, dict], label: str) -> str:
    """From :func:`.translation.dependence` of each offset key (``deps``)."""
    from .translation import SAME_REL

    out = []
    for key, dep in deps.items():
        d = dep.get(label)
        if not d or not d["compared"]:
            continue
        if d["same"]:
            out.append(f"translation invariant (its numbers agree to {SAME_REL:g} at every offset)")
        elif d["moves"]:
            first = min(d["moves"], key=lambda m: abs(m[0]))
            out.append(f"not translation invariant: {first[3]} moves by {_fmt(100 * first[2], 2)} % at "
                       f"{_fmt(first[0])} m")
        else:
            out.append("not translation invariant: its status changes with the offset")
    return "; ".join(out)


def analyse(ev: Evidence) -> list[Repair]:
    """Every repair preset of the sweep (an ``asmc_*`` inner loop), in the sweep's controller order, with its
    ladders, its table cells and page 1's statement."""
    keys = [k for k in ev.sweep.override_keys if k.startswith(LADDER_PREFIX)]   # a ladder sets one
    cols = ["controller_label", "scenario", "seed", "status", "t_fail", *VERSUS, *ev.sweep.scenario_keys, *keys]
    df = ev.df.loc[ev.df["status"] != "failed", [c for c in dict.fromkeys(cols) if c in ev.df]]  # slim: cheap takes
    preset = preset_of(ev.df).loc[df.index]
    plain = np.logical_and.reduce([df[k] == "?" for k in keys]) if keys else np.ones(len(df), bool)
    labels = {p: g["controller_label"].iloc[0] for p, g in df[plain].groupby(preset[plain], sort=False)}
    baselines = {b: labels[b] for b in BASELINES if b in labels}
    refs = {**{c: c for c in ev.laws["paper"] if c in labels.values()}, **baselines}
    tau_a = tau_authority(ev)
    from .translation import dependence, offset_keys

    deps = {k: dependence(ev, k) for k in offset_keys(ev)}
    out = []
    for p in sorted(labels, key=lambda x: ev.sweep.controllers.index(labels[x])
                    if labels[x] in ev.sweep.controllers else len(labels)):
        label = labels[p]
        kind = str((((ev.configs.get(label) or {}).get("controller") or {}).get("inner") or {}).get("kind"))
        if not is_asmc(kind) or kind == ASMC:
            continue
        rep = Repair(p, kind, label)
        rep.ladders = ladders(ev, df[preset == p], keys)
        for lad in rep.ladders:
            lad.context = context(df, lad, refs)
        own = df[df["controller_label"] == label]
        off, dt = _key(ev, "offset_x"), _key(ev, "dt")
        at0 = own if off is None else own[own[off].astype(float).abs() == own[off].astype(float).abs().min()]
        f = failures(at0)
        rep.cells["ladder"] = "; ".join(ladder_text(lad, tau_a) for lad in rep.ladders)
        rep.cells["runs"] = (fail_text(f) if f["bad"] else f"none of {f['n']} runs diverged or was lost") + (
            " (" + ", ".join(f"{s}: {int(n)}" for s, n in at0[at0["status"].isin(FAILED)]
                             .groupby("scenario", sort=False).size().items()) + ")" if f["bad"] else "")
        rep.cells["dt"] = axis_text(ev, at0, dt, "ms", 1e3) if dt else ""
        rep.cells["offset"] = "; ".join(t for t in (axis_text(ev, own, off, "m") if off else "",
                                                     invariance(deps, label)) if t)
        rep.cells["versus"] = versus(df, label, {b: lb for b, lb in baselines.items() if lb != label})
        scen = set(own["scenario"])
        ref_rows = {n: df[(df["controller_label"] == lb) & df["scenario"].isin(scen)] for n, lb in refs.items()}
        rep.finding = finding(rep, own, ref_rows, deps, tau_a)
        out.append(rep)
    return out


def finding(rep: Repair, own: pd.DataFrame, refs: dict[str, pd.DataFrame], deps: dict, tau_a: float) -> str:
    """The plain statement of page 1: where it holds and what that costs, where it breaks (``own``: its runs,
    ``refs``: the paper's law's and the baselines' runs in the same scenarios, by name)."""
    parts = [ladder_text(lad, tau_a, short=True) for lad in rep.ladders]
    bad = own[own["status"].isin(FAILED)]
    if len(own):
        if len(bad):
            first = bad.sort_values("t_fail").iloc[0]
            parts.append(f"{len(bad)} of its {len(own)} runs in this sweep fail (first: {first['scenario']}, "
                         f"{first['status']} at t = {_fmt(first['t_fail'])} s)")
        else:
            parts.append(f"none of its {len(own)} runs in this sweep fails")
        theirs = [f"{n} {int(r['status'].isin(FAILED).sum())} of {len(r)}" for n, r in refs.items() if len(r)]
        if theirs:
            parts.append("in the same scenarios " + ", ".join(theirs) + " fail")
    if rep.cells.get("versus"):
        parts.append(rep.cells["versus"].split("; ")[0])
    inv = invariance(deps, rep.label)
    parts += [inv.split(":")[0]] if inv else []
    return f"{rep.preset} ({REPAIRS.get(rep.kind, rep.kind)}): " + "; ".join(parts) + "."


def repair_section(ev: Evidence, number) -> dict | None:
    """Page 1's repair table and statements, or None when the sweep has no repair."""
    reps = analyse(ev)
    if not reps:
        return None
    cols = [c for c in ("ladder", "runs", "dt", "offset", "versus") if any(r.cells.get(c) for r in reps)]
    names = {"ladder": "ladder: the weakest setting that holds, and its cost", "runs": "this sweep's runs",
             "dt": "control period", "offset": "frame offset", "versus": "chattering and effort (vs "
             + " / ".join(BASELINES) + ")"}
    absent = [names[c].split(":")[0] for c in ("ladder", "dt", "offset") if c not in cols]
    note = (f"Not in this sweep: {', '.join(absent)} (python -m wmr_exp.pipeline repair runs them into the sweep "
            "repair_setup, whose report shows them)." if absent else "")
    return {"id": "repairs", "template": "repairs.html.j2", "number": number("Table"), "note": note,
            "tau_a": tau_authority(ev), "columns": [{"key": c, "title": names[c]} for c in cols],
            "rows": [{"preset": r.preset, "what": REPAIRS.get(r.kind, r.kind), "cells": [r.cells.get(c) or "–"
                                                                                      for c in cols]} for r in reps],
            "findings": [r.finding for r in reps], "repairs": reps}
