"""Findings generated from the data, not written by hand: who diverges or is lost and when,
where controllers part company, where each breaks along every numeric scenario axis (the
stress ladder, the frame offset, the time step), and which paired differences survive the
multiple-test correction, in the metric's units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .evidence import FAILED, Evidence, fail_text, failures

BREAK_SHARE = 0.5    # a controller "fails" at a level when at least this share of its runs there diverged or was lost
MAX_SIGNIFICANT = 10  # significant differences listed by name


@dataclass
class Finding:
    key: str
    title: str
    text: str
    items: list[str] = field(default_factory=list)


def _fmt(x, d=3):
    from .content import fmt

    return fmt(x, d)


def _unit(col):
    from .figures import metric_units

    return metric_units().get(col, "")


def _list(names: list[str]) -> str:
    """'a, b and c' ('a; b and c' when a name has a comma of its own)."""
    names = list(names)
    sep = "; " if any("," in n for n in names) else ", "
    return names[0] if len(names) == 1 else sep.join(names[:-1]) + " and " + names[-1]


# --------------------------------------------------------------------------- divergence and loss
def failure_finding(ev: Evidence) -> Finding:
    df = ev.df
    items, fine = [], []
    horizons = sorted({h for h in ev.horizon.values() if math.isfinite(h)})
    for c in ev.sweep.controllers:
        rows = df[(df["controller_label"] == c) & (df["status"] != "failed")]
        f = failures(rows)
        if not f["bad"]:
            fine.append(c)
            continue
        scen = list(dict.fromkeys(f["diverged_scenarios"] + f["lost_scenarios"]))
        shown = scen[:6] + ([f"{len(scen) - 6} more"] if len(scen) > 6 else [])
        where = (f"in every scenario ({len(scen)})" if len(scen) == rows["scenario"].nunique()
                 else f"in {len(scen)} of {rows['scenario'].nunique()} scenarios: {_list(shown)}")
        text = f"{c}: {fail_text(f)}, {where}"
        med = f["diverged_t"]
        if med:
            text += f"; median divergence time {_fmt(med[1])} s"
        items.append(text + ".")
    hz = " / ".join(f"{_fmt(h)} s" for h in horizons) or "?"
    if fine:
        items.append(f"{_list(fine)}: no run diverged or was lost within the horizon ({hz}).")
    n_bad = int(df["status"].isin(FAILED).sum())
    text = (f"{n_bad} of {len(df)} runs diverged or were lost." if n_bad
            else f"No run diverged or was lost within the horizon ({hz}).")
    return Finding("failures", "Divergence and loss of tracking", text, items)


# --------------------------------------------------------------------------- where controllers part
def parting_finding(ev: Evidence) -> Finding | None:
    """Scenarios where some controllers fail (≥ BREAK_SHARE of runs) while others never do."""
    df = ev.df[ev.df["status"] != "failed"]
    patterns: dict[tuple, list[str]] = {}
    for s, g in df.groupby("scenario", sort=False):
        share = g.groupby("controller_label")["status"].apply(lambda st: st.isin(FAILED).mean())
        fail = tuple(c for c in ev.sweep.controllers if share.get(c, 0) >= BREAK_SHARE)
        hold = tuple(c for c in ev.sweep.controllers if c in share and share[c] == 0)
        if fail and hold:
            patterns.setdefault((fail, hold), []).append(s)
    if not patterns:
        return None
    items = []
    order = sorted(patterns.items(), key=lambda kv: (len(kv[1]), kv[0]))
    for (fail, hold), scen in order:
        g = df[df["scenario"].isin(scen)]
        ftexts = []
        for c in fail:
            rows = g[g["controller_label"] == c]
            f = failures(rows)
            t = fail_text(f, of=False)
            lost = rows[rows["status"] == "lost"]
            if len(lost) and "ss_err_pos" in lost:
                e = pd.to_numeric(lost["ss_err_pos"], errors="coerce").dropna()
                if len(e):
                    t += f", s.s. error {_fmt(e.min())}" + (f"–{_fmt(e.max())}" if e.max() > e.min() else "") + " m"
            ftexts.append(f"{c} ({t})")
        held = g[g["controller_label"].isin(hold) & (g["status"] == "ok")]
        keep = ""
        if "peak_err_post" in held and pd.to_numeric(held["peak_err_post"], errors="coerce").notna().any():
            keep = f" (post-transient peak error ≤ {_fmt(pd.to_numeric(held['peak_err_post']).max())} m)"
        elif "ss_err_pos" in held and len(held):
            keep = f" (s.s. error ≤ {_fmt(pd.to_numeric(held['ss_err_pos'], errors='coerce').max())} m)"
        names = [f"{s} [{ev.describe[s]}]" if ev.describe.get(s) else s for s in scen[:4]]
        where = _list(names + ([f"{len(scen) - 4} more"] if len(scen) > 4 else []))
        items.append(f"Under {where}: {_list(ftexts)} {'fails' if len(fail) == 1 else 'fail'}, while "
                     f"{_list(list(hold))} {'keeps' if len(hold) == 1 else 'keep'} tracking{keep}.")
    return Finding("parting", "Where the controllers part", f"{len(order)} pattern(s) of failure:", items)


# --------------------------------------------------------------------------- numeric axes
def _numeric(values) -> list[float] | None:
    try:
        out = [float(v) for v in values]
    except (TypeError, ValueError):
        return None
    return out if all(math.isfinite(v) for v in out) else None


AXIS_NAMES = {"scale": "stress ladder (disturbance magnitude × scale)", "offset_x": "frame offset in x (m)",
              "offset_y": "frame offset in y (m)", "dt": "time step dt (s)", "iota": "dead-zone width ι",
              "duration": "horizon (s)"}


def numeric_axes(ev: Evidence) -> list[str]:
    """Scenario keys with at least three numeric values."""
    out = []
    for k in ev.sweep.scenario_keys:
        vals = ev.df[k].dropna().unique()
        if len(vals) >= 3 and _numeric(vals) is not None:
            out.append(k)
    return out


@dataclass
class Axis:
    key: str
    name: str
    levels: list[float]
    other_keys: list[str]                           # the other scenario keys
    groups: list[str]                               # their combinations ("" = one)
    cells: dict[tuple[str, str], dict]              # (controller, group) -> {fail, held, levels, status, t}
    units: dict[tuple[str, float], str] = field(default_factory=dict)   # (group, level) -> applied magnitudes
    instances: int = 0                              # the most runs of one controller at one level


def group_labels(df: pd.DataFrame, keys: list[str]) -> list[str]:
    """'disturbance=step, ...' per row: the values of the other scenario keys."""
    if not keys:
        return [""] * len(df)
    return [", ".join(f"{k.split('.')[-1]}={v}" for k, v in zip(keys, vals)) for vals in zip(*(df[k] for k in keys))]


def axis_breaks(ev: Evidence, key: str) -> Axis:
    df = ev.df[ev.df["status"] != "failed"].copy()
    df["_level"] = df[key].astype(float)
    others = [k for k in ev.sweep.scenario_keys if k != key]
    df["_group"] = group_labels(df, others)
    levels = sorted(df["_level"].unique())
    groups = list(dict.fromkeys(df["_group"]))
    cells, units = {}, {}
    if key.split(".")[-1] == "scale":   # the stress ladder: each rung in physical units
        from .levels import level_text

        for (g, lv, scen), rows in df.groupby(["_group", "_level", "scenario"], sort=False):
            cfg = ev.scenario_cfgs.get(scen)
            if cfg is not None:
                units.setdefault((g, float(lv)), level_text(cfg, rows))
    instances = int(df.groupby(["controller_label", "_group", "_level"]).size().max()) if len(df) else 0
    for (c, g), rows in df.groupby(["controller_label", "_group"], sort=False):
        share = rows.groupby("_level")["status"].apply(lambda st: st.isin(FAILED).mean())
        failing = [lv for lv in levels if share.get(lv, 0) >= BREAK_SHARE]
        held = [lv for lv in levels if lv in share.index and share[lv] == 0]
        cell = {"fail": failing, "held": held, "levels": list(share.index)}
        if failing:
            first = failing[0]
            at = rows[(rows["_level"] == first) & rows["status"].isin(FAILED)]
            cell["status"] = at["status"].mode().iloc[0]
            t = at["t_fail"].to_numpy(dtype=float)
            t = t[np.isfinite(t)]
            cell["t"] = float(np.median(t)) if t.size else math.nan
        cell["units"] = {lv: units.get((g, lv), "") for lv in levels}
        cells[(c, g)] = cell
    short = key.split(".")[-1]
    return Axis(key, AXIS_NAMES.get(short, key), levels, others, groups, cells, units, instances)


def cell_text(cell: dict | None) -> str:
    if not cell:
        return "–"
    if not cell["fail"]:
        return f"holds to {_fmt(max(cell['levels']))}"
    first = cell["fail"][0]
    below = [lv for lv in cell["held"] if lv < first]
    monotone = all(lv in cell["fail"] for lv in cell["levels"] if lv >= first)
    units = cell.get("units") or {}

    def unit(lv):
        return f" ({units[lv]})" if units.get(lv) else ""

    text = f"{cell['status']} at {_fmt(first)}{unit(first)}" + ("" if monotone else " (not at every level above)")
    if math.isfinite(cell.get("t", math.nan)):
        text += f", t ≈ {_fmt(cell['t'])} s"
    if below:
        text += f"; holds to {_fmt(max(below))}{unit(max(below))}"
    elif first == min(cell["levels"]):
        text += " (already at the lowest level)"
    return text


def axis_finding(ev: Evidence, ax: Axis) -> Finding:
    items = []
    for c in ev.sweep.controllers:
        cells = [(g, ax.cells.get((c, g))) for g in ax.groups]
        cells = [(g, cell) for g, cell in cells if cell]
        if not cells:
            continue
        broke = [(g, cell) for g, cell in cells if cell["fail"]]
        if not broke:
            items.append(f"{c}: holds at every level up to {_fmt(max(ax.levels))}"
                         + (f" in all {len(cells)} groups" if len(cells) > 1 else "") + ".")
            continue
        firsts = [cell["fail"][0] for _, cell in broke]
        lo, hi = min(firsts), max(firsts)
        where = "" if len(ax.groups) == 1 else f" in {len(broke)} of {len(cells)} groups"
        items.append(f"{c}: breaks at {_fmt(lo)}" + (f"–{_fmt(hi)}" if hi > lo else "") + where + " ("
                     + "; ".join(f"{g + ': ' if g else ''}{cell_text(cell)}" for g, cell in broke[:4])
                     + ("; …" if len(broke) > 4 else "") + ").")
    lv = ", ".join(_fmt(v) for v in ax.levels)
    inst = (f" {ax.instances} instance(s) per controller and level" + (
        ": each break point comes from a single instance (a sweep with scenario=drawn and several seeds draws more)."
        if ax.instances == 1 else ".") if ax.instances else "")
    return Finding(f"axis-{ax.key}", f"Break points along {ax.name}",
                   f"Levels {lv}; a controller breaks at the first level where at least {BREAK_SHARE:.0%} of its "
                   f"runs diverge or are lost.{inst}", items)


# --------------------------------------------------------------------------- significance
def significance_finding(tests: list[dict], family: int, alpha: float, note: str = "") -> Finding:
    """``tests``: every paired test of the report (dicts with scenario, controller, reference, metric, n,
    n_worst, diff, lo, hi, p, p_holm). A test whose median difference is infinite only says that one side
    diverged on most seeds: those are summarised per scenario, the finite effects listed."""
    if not family:
        return Finding("significance", "Significant differences", note or "No paired test was run.")
    sig = [t for t in tests if t["p_holm"] < alpha]
    finite = sorted((t for t in sig if math.isfinite(t["diff"])), key=lambda t: (t["p_holm"], -abs(t["diff"])))
    infinite = [t for t in sig if not math.isfinite(t["diff"])]
    head = (f"{len(sig)} of the {family} paired tests (Wilcoxon signed-rank against {tests[0]['reference']}, Holm over "
            f"all {family}) are significant at {alpha:g}.")
    if not sig:
        best = min(tests, key=lambda t: t["p_holm"])
        head = (f"None of the {family} paired tests is significant at {alpha:g} after Holm's correction; the "
                f"smallest corrected p is {_fmt(best['p_holm'], 2)} ({best['controller']} − {best['reference']} on "
                f"{best['metric']}, {best['scenario']}, n = {best['n']}).")
    items = []
    groups: dict[tuple[str, bool], list[dict]] = {}
    for t in infinite:   # −∞: the reference diverged (+∞, the worst value) where the other did not
        groups.setdefault((t["scenario"], t["diff"] < 0), []).append(t)
    for (scen, ref_failed), ts in groups.items():
        ctrls = list(dict.fromkeys(t["controller"] for t in ts))
        who = ts[0]["reference"] if ref_failed else _list(ctrls)
        items.append(f"{scen}: {len(ts)} test(s) of {_list(ctrls)} against {ts[0]['reference']} are significant "
                     f"because {who} diverged on most seeds (median difference {'−' if ref_failed else '+'}∞; "
                     f"p_Holm ≥ {_fmt(min(t['p_holm'] for t in ts), 2)}).")
    for t in finite[:MAX_SIGNIFICANT]:
        u = _unit(t["metric"])
        ci = (f" [{_fmt(t['lo'])}, {_fmt(t['hi'])}]" if math.isfinite(t.get("lo", math.nan))
              and math.isfinite(t.get("hi", math.nan)) else "")
        items.append(f"{t['scenario']}: {t['controller']} − {t['reference']} on {t['metric']} = {_fmt(t['diff'])}{ci} "
                     f"{u} (median paired difference" + (", 95 % BCa CI" if ci else "") + f"; p_Holm = "
                     f"{_fmt(t['p_holm'], 2)}, n = {t['n']})")
    more = len(finite) - min(len(finite), MAX_SIGNIFICANT)
    if more:
        items.append(f"… and {more} more with a finite effect (appendix A lists every test).")
    if sig and not finite:
        items.append("No significant difference with a finite effect: every one comes from a divergence.")
    return Finding("significance", "Significant differences", head + (" " + note if note else ""), items)
