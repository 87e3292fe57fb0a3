"""The dead zone's boundary on page 1 (issue 24, ``+sweep=deadzone``): the width ι of (31)–(33) at which the
divergence stops, against the control period dt and the noise level, and the noise-driven ‖s‖ floor it is
compared with.

A sweep qualifies when its dead-zone controllers (adaptation (31)–(33)) run a ladder of
``controller.inner.iota``. Per cell (the other scenario keys: ``sim.dt``, ``scenario.scale``, the noise level
as a multiple of the default noise):

* P(ι): the share of the cell's runs (seeds) that diverged or were lost within the horizon;
* ι*: the ι at which the divergence stops, the smallest ladder value from which P < 1/2 at every wider ι; it
  lies in (ι₋, ι*], ι₋ the ladder value below it; "≤ ι_min" or "> ι_max" when the ladder does not bracket it;
* the ‖s‖ floor: the median over seeds of max_{t ≥ T_tr} ‖s‖ ≤ (s1_max_post² + s2_max_post²)^½ in the runs of
  the widest ι, where ξ̂ no longer adapts after the transient, so ‖s‖ is what the noise drives.

The hypothesis "the dead zone fails once the floor exceeds ι" predicts ι₋ < floor ≤ ι* in every cell (the runs
fail at ι₋ below the floor and hold at ι* above it): it is said to hold when every cell meets it; the ratios
ι*/floor are given with the least-squares slope of log ι* on log floor (1 when ι* is proportional to the floor,
up to the ladder's steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .evidence import FAILED, Evidence

IOTA = "controller.inner.iota"
HALF = 0.5


def _fmt(x, d=3):
    from .content import fmt

    return fmt(x, d)


@dataclass
class Cell:
    """One (dt, noise) cell: its ladder and what is read from it."""

    name: str
    values: dict[str, str]             # scenario key -> value
    iota: list[float]                  # ladder values, ascending
    p_fail: list[float]                # share of runs that failed, per ι
    n: list[int]
    t_fail: list[float]                # median failure time, per ι (nan where none failed)
    star: float = math.nan             # ι*, nan when not bracketed
    bracket: tuple = (math.nan, math.nan)
    side: str = ""                     # "", "<" (every ι holds) or ">" (none does)
    floor: float = math.nan


def crossing(iota: list[float], p: list[float]) -> tuple[float, tuple, str]:
    """ι*: the smallest ladder ι from which fewer than half the runs fail at it and every wider ι; the bracket
    (the ladder value below it, ι*); the side ('<' when even the smallest ι holds, '>' when the widest fails)."""
    above = [i for i, x in enumerate(p) if x >= HALF]
    if not above:
        return iota[0], (math.nan, iota[0]), "<"
    k = above[-1]
    if k == len(iota) - 1:
        return math.nan, (iota[-1], math.nan), ">"
    return iota[k + 1], (iota[k], iota[k + 1]), ""


def s_norm_max(rows: pd.DataFrame) -> pd.Series:
    """(s1_max_post² + s2_max_post²)^½: a bound of max ‖s‖ after the transient, per run."""
    return np.hypot(pd.to_numeric(rows["s1_max_post"], errors="coerce"),
                    pd.to_numeric(rows["s2_max_post"], errors="coerce"))


def cells(ev: Evidence) -> list[Cell]:
    df = ev.df
    if IOTA not in df or not ev.laws["deadzone"]:
        return []
    df = df[df["controller_label"].isin(ev.laws["deadzone"]) & (df[IOTA] != "?") & (df["status"] != "failed")]
    if df[IOTA].nunique() < 2:
        return []
    keys = [k for k in ev.sweep.scenario_keys if df[k].nunique() > 1]
    out = []
    for vals, g in df.groupby([df[k] for k in keys] if keys else [[""] * len(df)], sort=False):
        vals = vals if isinstance(vals, tuple) else (vals,)
        iota = sorted({float(v) for v in g[IOTA]})
        lv = g[IOTA].astype(float)
        p, n, t = [], [], []
        for v in iota:
            h = g[lv == v]
            bad = h[h["status"].isin(FAILED)]
            p.append(len(bad) / len(h))
            n.append(len(h))
            t.append(float(bad["t_fail"].median()) if len(bad) else math.nan)
        c = Cell(", ".join(f"{k.split('.')[-1]}={v}" for k, v in zip(keys, vals)), dict(zip(keys, vals)), iota, p,
                 n, t)
        c.star, c.bracket, c.side = crossing(iota, p)
        widest = g[(lv == iota[-1]) & (g["status"] == "ok")]
        if len(widest):
            c.floor = float(s_norm_max(widest).median())
        out.append(c)
    return out


def hypothesis(cs: list[Cell]) -> dict:
    """Whether every cell's floor lies in its bracket (ι₋, ι*]; the ratios ι*/floor where it does and where not,
    and the slope of log ι* on log floor."""
    judged = [c for c in cs if math.isfinite(c.floor)]
    inside = [c for c in judged if not c.side and c.bracket[0] < c.floor <= c.bracket[1]]
    outside = [c for c in judged if c not in inside]

    def ratios(group):
        r = [c.star / c.floor for c in group if math.isfinite(c.star)]
        return (min(r), max(r)) if r else None

    pts = [(math.log(c.floor), math.log(c.star)) for c in judged if math.isfinite(c.star)]
    slope = float(np.polyfit(*zip(*pts), 1)[0]) if len({x for x, _ in pts}) > 1 else math.nan
    return {"n": len(judged), "inside": len(inside), "holds": bool(judged) and not outside,
            "ratio": ratios(inside), "ratio_out": ratios(outside), "slope": slope, "outside": outside}


def _range(r) -> str:
    return _fmt(r[0]) if r[0] == r[1] else f"{_fmt(r[0])}–{_fmt(r[1])}"


def statement(cs: list[Cell], h: dict) -> str:
    """Page 1's answer."""
    if not h["n"]:
        return ("The dead zone's ladder has no run at its widest ι that kept tracking: the ‖s‖ floor cannot be "
                "measured, so the hypothesis is not tested.")
    slope = f"; slope of log ι* on log floor {_fmt(h['slope'])}" if math.isfinite(h["slope"]) else ""
    ok = (f"the runs fail at ι₋ below the noise-driven ‖s‖ floor and hold at ι* above it, ι*/floor = "
          f"{_range(h['ratio'])}" if h["ratio"] else "")
    if h["holds"]:
        return f"The hypothesis holds in all {h['n']} cells: {ok}{slope}."
    text = f"The hypothesis holds in {h['inside']} of {h['n']} cells" + (f" ({ok})" if ok else "") + ", not in "
    parts = []
    for c in h["outside"]:
        if c.side == ">":
            parts.append(f"{c.name} (every ι fails, the floor {_fmt(c.floor)})")
        elif c.star < c.floor:
            parts.append(f"{c.name} (it holds already at ι* = {_fmt(c.star)}, {_fmt(c.star / c.floor)}× the floor)")
        else:
            parts.append(f"{c.name} (it fails at ι₋ = {_fmt(c.bracket[0])}, {_fmt(c.bracket[0] / c.floor)}× the floor)")
    return text + "; ".join(parts) + slope + "."


def dt_effect(cs: list[Cell]) -> str:
    """Whether the control period moves the boundary or only the failure times, at each noise level."""
    dt = next((k for c in cs for k in c.values if k.split(".")[-1] == "dt"), None)
    if dt is None:
        return ""
    parts = []
    others = sorted({tuple((k, v) for k, v in c.values.items() if k != dt) for c in cs})
    for o in others:
        mine = sorted((c for c in cs if tuple((k, v) for k, v in c.values.items() if k != dt) == o),
                      key=lambda c: -float(c.values[dt]))
        name = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in o)
        stars = " / ".join(f"> {_fmt(c.iota[-1])}" if c.side == ">" else _fmt(c.star) for c in mine)
        parts.append(f"{name + ': ' if name else ''}ι* = {stars} at dt = "
                     f"{' / '.join(_fmt(1e3 * float(c.values[dt])) for c in mine)} ms, the median failure at "
                     f"ι = {_fmt(mine[0].iota[0])} at t = {' / '.join(_fmt(c.t_fail[0]) for c in mine)} s")
    return "; ".join(parts) + "."


def fig_boundary(cs: list[Cell]):
    """ι* (and its bracket) against dt, one line per noise level, with the ‖s‖ floor dashed."""
    from . import figures as F

    dt = next((k for c in cs for k in c.values if k.split(".")[-1] == "dt"), None)
    if dt is None:
        return None
    fig = F.new_figure(F.HALF_WIDTH, 2.6, margins=(0.7, 0.2, 0.45, 0.5))
    ax = fig.add_subplot()
    groups = sorted({tuple((k, v) for k, v in c.values.items() if k != dt) for c in cs})
    for i, o in enumerate(groups):
        mine = sorted((c for c in cs if tuple((k, v) for k, v in c.values.items() if k != dt) == o),
                      key=lambda c: float(c.values[dt]))
        x = np.array([1e3 * float(c.values[dt]) for c in mine])
        color = F.PALETTE[i % len(F.PALETTE)]
        name = ", ".join(f"{k.split('.')[-1]}={v}" for k, v in o) or "ι*"
        y = np.array([c.star for c in mine])
        lo = np.array([c.bracket[0] for c in mine])
        hi = np.array([c.bracket[1] for c in mine])
        ax.plot(x, y, "o-", color=color, label=f"ι*, {name}")
        ok = np.isfinite(lo) & np.isfinite(hi)
        ax.vlines(x[ok], lo[ok], hi[ok], color=color, alpha=0.4, lw=3)
        fl = np.array([c.floor for c in mine])
        ax.plot(x, fl, "--", color=color, label=f"‖s‖ floor, {name}")
        for arr in (y, lo, hi, fl):
            F.show(ax, x[np.isfinite(arr)], arr[np.isfinite(arr)])
    ax.set_xscale("log")
    ax.set_yscale("log")
    F.fit(ax)
    ax.set_xlabel("control period dt (ms)")
    ax.set_ylabel("ι, ‖s‖")
    F.top_legend(fig, ax, ncols=3)
    return F.finish(fig, "deadzone-boundary", "The dead zone's boundary", "")


def deadzone_section(ev: Evidence, number) -> dict | None:
    """Page 1's dead-zone table, figure and answer, or None when the sweep has no ι ladder."""
    cs = cells(ev)
    if not cs:
        return None
    h = hypothesis(cs)
    from . import figures as F

    with F.style():
        fig = fig_boundary(cs)
    if fig is not None:
        fig.caption = ("ι* (dots: the ladder's ι from which fewer than half the runs diverge or are lost within the "
                       "horizon; bar: down to the ladder value below it, where most fail) and the ‖s‖ floor (dashed: "
                       "median over seeds of max ‖s‖ after T_tr at the widest ι) against dt, per noise level. What to "
                       "see: whether the dots follow the dashed lines.")
    rows = [{"cell": c.name, "p": " / ".join(_fmt(100 * x, 3) for x in c.p_fail),
             "star": (f"≤ {_fmt(c.iota[0])}" if c.side == "<" else f"> {_fmt(c.iota[-1])}" if c.side == ">"
                      else f"({_fmt(c.bracket[0])}, {_fmt(c.bracket[1])}]"),
             "floor": _fmt(c.floor), "ratio": (f"{_fmt(c.bracket[0] / c.floor)}–{_fmt(c.star / c.floor)}"
                                               if math.isfinite(c.star) and not c.side else "–"),
             "n": max(c.n)} for c in cs]
    return {"id": "deadzone", "template": "deadzone.html.j2", "number": number("Table"), "figs": [fig] if fig else [],
            "iota": " / ".join(_fmt(v) for v in cs[0].iota), "rows": rows, "answer": statement(cs, h),
            "dt": dt_effect(cs), "hypothesis": h, "cells": cs}
