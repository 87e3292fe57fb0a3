"""Sweep-level figures of the report's body: per-scenario comparisons (never pooled over
unlike scenarios), when runs fail, and metrics along each numeric scenario axis."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from matplotlib.ticker import LogLocator, MaxNLocator, NullFormatter

from . import figures as F
from .evidence import FAILED

MARKERS = ["o", "s", "D", "^", "v", "P", "X", "<", ">"]
MANY_MARKERS = 400
AXIS_PANELS = 12   # panels per figure along a numeric axis (more groups: more figures)


def _label_margin(names: list[str]) -> float:
    """Left margin (inches) that fits the longest row label at 7 pt."""
    return min(3.2, 0.35 + 0.056 * max((len(n) for n in names), default=8))


def _cell_values(st, c, m) -> list[float]:
    cell = st.table.get(c, {}).get(m)
    if cell is None or not cell.n:
        return []
    return [float(v) for v in (cell.mean, cell.lo, cell.hi) if np.isfinite(v)]


def _markers(controllers):
    return {c: MARKERS[i % len(MARKERS)] for i, c in enumerate(controllers)}


def fig_dots(scen_stats, controllers: list[str], metrics: list[str], col: dict, key: str = "dots") -> F.Fig | None:
    """Per scenario (rows) and metric (panels): each controller's mean with its CI; no pooling."""
    metrics = [m for m in metrics if any(np.isfinite(st.table[c][m].mean) and st.table[c][m].mean > 0
                                         for st in scen_stats for c in st.table if m in st.table[c])]
    if not metrics or not scen_stats:
        return None
    names = [st.name for st in scen_stats]
    n = len(names)
    mk = _markers(controllers)
    width = F.WIDE_WIDTH
    fig = F.new_figure(width, 1.2 + 0.5 * n, margins=(_label_margin(names), 0.3, 0.62, 0.45), wspace=0.3)
    axes = fig.subplots(1, len(metrics), sharey=True, squeeze=False)[0]
    k = len(controllers)
    offs = {c: (i - (k - 1) / 2) * min(0.8 / max(k, 1), 0.16) for i, c in enumerate(controllers)}
    for ax, m in zip(axes, metrics):
        vals = [v for st in scen_stats for c in controllers for v in _cell_values(st, c, m)]
        log = bool(vals) and min(vals) > 0 and max(vals) / min(vals) > 30
        if log:
            ax.set_xscale("log")
            ax.xaxis.set_major_locator(LogLocator(numticks=4))
            ax.xaxis.set_minor_formatter(NullFormatter())
        for row, st in enumerate(scen_stats):
            for c in controllers:
                cell = st.table.get(c, {}).get(m)
                if cell is None:
                    continue
                y = row + offs[c]
                if cell.n and np.isfinite(cell.mean) and (cell.mean > 0 or not log):
                    lo, hi = cell.lo, cell.hi
                    if np.isfinite(lo) and np.isfinite(hi) and (lo > 0 or not log):
                        ax.plot([lo, hi], [y, y], color=col[c], lw=1.2)
                        F.show(ax, [lo, hi], [y, y])
                    ax.plot([cell.mean], [y], mk[c], color=col[c], ms=4,
                            mfc="white" if getattr(cell, "single", False) else col[c])
                    F.show(ax, [cell.mean], [y])
        F.show(ax, [], [-0.5, n - 0.5])
        F.fit(ax)
        if not log:
            ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_ylim(n - 0.5, -0.5)
        ax.set_title(f"{m} ({F.metric_units().get(m, '')})", fontsize=8)
        ax.grid(axis="y", visible=False)
        ax.tick_params(axis="y", length=0)
    axes[0].set_yticks(range(n), names, fontsize=7)
    for y in range(1, n):
        for ax in axes:
            ax.axhline(y - 0.5, color="0.85", lw=0.5)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=col[c], marker=mk[c], ls="-", ms=4) for c in controllers]
    F.top_legend(fig, None, ncols=min(6, len(controllers)), handles=handles, labels=list(controllers))
    return F.finish(fig, key, "Headline metrics per scenario", "")


def fig_failures(df: pd.DataFrame, scenarios: list[str], controllers: list[str], col: dict,
                 horizon: float, key: str = "failures") -> F.Fig | None:
    """When each run that diverged (×) or was lost (○) stopped tracking, per scenario."""
    bad = df[df["status"].isin(FAILED) & np.isfinite(df["t_fail"])]
    if bad.empty:
        return None
    rows = [s for s in scenarios if s in set(bad["scenario"])]
    n = len(rows)
    mk = {"diverged": "x", "lost": "o"}
    fig = F.new_figure(F.WIDE_WIDTH, 1.2 + 0.34 * n, margins=(_label_margin(rows), 0.2, 0.55, 0.5))
    ax = fig.add_subplot()
    k = len(controllers)
    offs = {c: (i - (k - 1) / 2) * min(0.8 / max(k, 1), 0.16) for i, c in enumerate(controllers)}
    for row, s in enumerate(rows):
        g = bad[bad["scenario"] == s]
        for c in controllers:
            h = g[g["controller_label"] == c]
            for status, hh in h.groupby("status"):
                t = hh["t_fail"].to_numpy(dtype=float)
                y = np.full(t.shape, row + offs[c])
                ax.plot(t, y, mk[status], color=col[c], ms=4, mfc="none" if status == "lost" else col[c])
                F.show(ax, t, y)
    F.show(ax, [0, horizon], [-0.5, n - 0.5])
    F.fit(ax, xlim=(0, horizon))
    ax.set_ylim(n - 0.5, -0.5)
    ax.set_yticks(range(n), rows, fontsize=7)
    ax.grid(axis="y", visible=False)
    ax.set_xlabel("t at which the run diverged (×) or from which it was lost (○) (s)")
    from matplotlib.lines import Line2D

    present = [c for c in controllers if c in set(bad["controller_label"])]
    handles = [Line2D([], [], color=col[c], marker="x", ls="none", ms=5) for c in present]
    F.top_legend(fig, None, ncols=6, handles=handles, labels=present)
    # many markers make an SVG that WeasyPrint draws slowly (~1 s per 1,000): a PNG then
    return F.finish(fig, key, "When runs fail", "", png=len(bad) > MANY_MARKERS)


def fig_axis(ax_info, df: pd.DataFrame, controllers: list[str], col: dict, dash: dict, metric: str,
             key: str, groups: list[str]) -> F.Fig | None:
    """``metric`` (median over the runs that kept tracking) against the level of a numeric axis,
    one panel per group of the other scenario keys in ``groups`` (at most AXIS_PANELS); × on the
    top edge where a controller breaks (at least BREAK_SHARE of its runs there diverged or were lost)."""
    from .findings import BREAK_SHARE, group_labels

    d = df[df["status"] != "failed"].copy()
    d["_level"] = d[ax_info.key].astype(float)
    d["_group"] = group_labels(d, ax_info.other_keys)
    groups = groups[:AXIS_PANELS]
    ncol = min(3, len(groups))
    nrow = int(math.ceil(len(groups) / ncol))
    fig = F.new_figure(F.WIDE_WIDTH, 0.9 + 2.0 * nrow, margins=(0.75, 0.2, 0.6, 0.5), hspace=0.6, wspace=0.3)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    levels = np.array(ax_info.levels, dtype=float)
    logx = bool(np.all(levels > 0) and levels.max() / levels.min() >= 10)
    pos = levels[levels > 0]
    symlog = bool(not logx and levels.min() == 0 and pos.size >= 2 and pos.max() / pos.min() >= 10)
    drawn_any = False
    for ax, g in zip(axes, groups):
        sub = d[d["_group"] == g]
        if logx:
            ax.set_xscale("log")
        elif symlog:   # a ladder that starts at 0 (the frame offset): linear to the first rung, log above
            ax.set_xscale("symlog", linthresh=float(pos.min()), linscale=0.5)
        vals = pd.to_numeric(sub.loc[sub["status"] == "ok", metric], errors="coerce")
        if (vals > 0).any():
            ax.set_yscale("log")
        breaks = []
        for c in controllers:
            h = sub[sub["controller_label"] == c]
            if h.empty:
                continue
            med = h[h["status"] == "ok"].groupby("_level")[metric].median()
            med = med[np.isfinite(med) & ((med > 0) if ax.get_yscale() == "log" else True)]
            if len(med):
                ax.plot(med.index, med.to_numpy(), color=col[c], ls=dash[c], marker="o", ms=3, lw=1.0)
                F.show(ax, med.index.to_numpy(), med.to_numpy())
                drawn_any = True
            share = h.groupby("_level")["status"].apply(lambda st: st.isin(FAILED).mean())
            brk = share[share >= BREAK_SHARE].index.to_numpy(dtype=float)
            if brk.size:
                breaks.append((brk, col[c]))
        F.show(ax, levels, [])
        F.fit(ax, xlim=(float(levels.min()), float(levels.max()) * 1.1) if symlog else None)
        y1 = ax.get_ylim()[1]
        for brk, color in breaks:
            ax.plot(brk, np.full(brk.shape, y1), "x", color=color, ms=6, mew=1.6, clip_on=False, zorder=6)
        ax.set_title(g or ax_info.name, fontsize=7.5, loc="left")
        ax.set_xlabel(ax_info.key.split(".")[-1], fontsize=7)
        F.few_ticks(ax, 4, 4)
    for ax in axes[len(groups):]:
        ax.set_axis_off()
    if not drawn_any:
        return None
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=col[c], ls=dash[c], marker="o", ms=3) for c in controllers]
    F.top_legend(fig, None, ncols=6, handles=handles, labels=list(controllers))
    return F.finish(fig, key, f"{metric} along {ax_info.name}", "")
