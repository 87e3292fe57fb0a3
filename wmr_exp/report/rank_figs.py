"""Figures of the rankings and of failure as time to event: critical-difference diagrams (Demšar
2006), Kaplan–Meier curves, performance profiles. SVG, drawn in the calling process (small)."""

from __future__ import annotations

import math

import numpy as np

from . import figures as F

CD_HEIGHT = 0.36          # inches per label row of a CD diagram
LABEL_PT = 6.5


def _label_inches(names) -> float:
    return 0.06 + 0.052 * max((len(n) for n in names), default=8)   # 6.5 pt DejaVu Sans, with the rank


def _cd_axes(ax, rk, col: dict, title: str, width_in: float) -> None:
    """One critical-difference diagram: the rank axis (1 = best, left), each controller's average rank
    with a leader line to its name (best half left, the rest right), a bar under each group whose ranks
    differ by less than the CD, and the CD itself above the axis."""
    k = len(rk.controllers)
    order = rk.order()
    r = rk.avg_ranks
    lab = _label_inches([f"{c} {r[c]:.2f}" for c in order])
    axis_in = max(width_in - 2 * lab - 0.3, 0.8)
    unit = (k - 1) / axis_in                 # rank units per inch
    gap = 0.12 * unit
    x_left, x_right = 1 - gap, k + gap
    ax.set_xlim(x_left - lab * unit - 0.05 * unit, x_right + lab * unit + 0.05 * unit)
    half = (len(order) + 1) // 2
    rows = max(half, len(order) - half)
    ax.set_ylim(-(rows + 0.4), 1.7)
    ax.set_xticks([])
    ax.set_yticks([])
    ax.axis("off")
    ax.plot([1, k], [0, 0], color="0.2", lw=0.8)
    for i in range(1, k + 1):
        ax.plot([i, i], [0, 0.18], color="0.2", lw=0.6)
        ax.text(i, 0.3, str(i), ha="center", va="bottom", fontsize=LABEL_PT)
    if math.isfinite(rk.cd) and rk.cd > 0:
        x0 = 1.0
        ax.plot([x0, x0 + rk.cd], [1.2, 1.2], color="0.2", lw=1.0)
        ax.plot([x0, x0], [1.1, 1.3], color="0.2", lw=0.8)
        ax.plot([x0 + rk.cd, x0 + rk.cd], [1.1, 1.3], color="0.2", lw=0.8)
        ax.text(x0 + rk.cd + 0.08 * unit, 1.2, f"CD = {rk.cd:.2f}", ha="left", va="center", fontsize=LABEL_PT)
    for j, c in enumerate(order):
        left = j < half
        row = j if left else len(order) - 1 - j
        y = -(row + 0.9)
        xe = x_left if left else x_right
        ax.plot([r[c], r[c], xe], [0, y, y], color=col.get(c, "0.3"), lw=0.8)
        ax.plot([r[c]], [0], "o", color=col.get(c, "0.3"), ms=3)
        ax.text(xe + (-0.04 * unit if left else 0.04 * unit), y, f"{c} {r[c]:.2f}", ha="right" if left else "left",
                va="center", fontsize=LABEL_PT)
    for g, grp in enumerate(rk.groups):
        y = -0.2 - 0.16 * g
        ax.plot([r[grp[0]] - 0.03, r[grp[-1]] + 0.03], [y, y], color="0.1", lw=2.0, solid_capstyle="butt")
    p = "p < 1e-10" if rk.p < 1e-10 else f"p = {rk.p:.2g}" if math.isfinite(rk.p) else "p n/a"
    chi = f"χ² = {rk.chi2:.3g}, " if math.isfinite(rk.chi2) else ""
    ax.set_title(f"{title}: Friedman {chi}{p}, N = {rk.n_blocks}", fontsize=7, loc="left", pad=1)


def fig_cd(rankings: dict, metrics: list[str], col: dict, key: str, ncols: int = 2,
           width: float = F.WIDE_WIDTH) -> F.Fig | None:
    """Critical-difference diagrams, one per metric (those with a ranking of at least 3 controllers)."""
    metrics = [m for m in metrics if m in rankings and len(rankings[m].avg_ranks) >= 2]
    if not metrics:
        return None
    k = max(len(rankings[m].controllers) for m in metrics)
    rows_per = (k + 1) // 2
    ncols = min(ncols, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    h_panel = 0.42 + 0.17 * rows_per
    fig = F.new_figure(width, 0.05 + nrows * h_panel * 1.25, margins=(0.05, 0.05, 0.18, 0.02), hspace=0.25,
                       wspace=0.06)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    units = F.metric_units()
    panel_w = (width - 0.1) / ncols * 0.95
    for i, m in enumerate(metrics):
        _cd_axes(axes[i // ncols, i % ncols], rankings[m], col, f"{m} ({units.get(m, '')})", panel_w)
    for j in range(len(metrics), nrows * ncols):
        axes[j // ncols, j % ncols].axis("off")
    return F.finish(fig, key, "Average ranks and critical differences", "", png=True)


def _steps(t: np.ndarray, s: np.ndarray, horizon: float):
    """A KM step function from t = 0 (S = 1) to the horizon."""
    x = np.concatenate([[0.0], np.repeat(t, 2), [horizon]])
    y = np.concatenate([[1.0, 1.0], np.repeat(s, 2)])
    n = min(x.size, y.size)
    return x[:n], y[:n]


def fig_km(curves: dict, scenarios: list[str], controllers: list[str], col: dict, dash: dict, key: str,
           ncols: int = 4, width: float = F.WIDE_WIDTH, pooled=None) -> F.Fig | None:
    """Kaplan–Meier curves, one panel per scenario (or one pooled panel: ``pooled`` = {controller: Curve})."""
    panels = [("all scenarios", pooled)] if pooled is not None else \
        [(s, {c: curves[(s, c)] for c in controllers if (s, c) in curves}) for s in scenarios]
    panels = [(s, p) for s, p in panels if p]
    if not panels:
        return None
    ncols = min(ncols, len(panels))
    nrows = math.ceil(len(panels) / ncols)
    top = 0.55 if width >= F.WIDE_WIDTH else 0.75
    fig = F.new_figure(width, top + 0.2 + 1.45 * nrows, margins=(0.5, 0.12, top, 0.42), hspace=0.55, wspace=0.12)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
    hmax = max((cv.horizon for _, p in panels for cv in p.values() if math.isfinite(cv.horizon)), default=1.0)
    for i, (s, p) in enumerate(panels):
        ax = axes[i // ncols, i % ncols]
        for c in controllers:
            cv = p.get(c)
            if cv is None or not cv.n:
                continue
            h = cv.horizon if math.isfinite(cv.horizon) else hmax
            x, y = _steps(cv.t, cv.s, h) if cv.t.size else (np.array([0.0, h]), np.array([1.0, 1.0]))
            ax.plot(x, y, color=col[c], ls=dash[c], lw=1.0)
            F.show(ax, x, y, c)
        F.show(ax, [0.0, hmax], [0.0, 1.0])
        F.fit(ax, xlim=(0.0, hmax))
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(s, fontsize=7, loc="left", pad=2)
        F.few_ticks(ax, 4, 3)
        if i % ncols == 0:
            ax.set_ylabel("share tracking")
        if i // ncols == nrows - 1:
            ax.set_xlabel("t (s)")
    for j in range(len(panels), nrows * ncols):
        axes[j // ncols, j % ncols].axis("off")
    from matplotlib.lines import Line2D

    shown = [c for c in controllers if any(c in p for _, p in panels)]
    handles = [Line2D([], [], color=col[c], ls=dash[c], lw=1.2) for c in shown]
    F.top_legend(fig, None, ncols=min(7 if width >= F.WIDE_WIDTH else 3, len(shown)), handles=handles, labels=shown)
    return F.finish(fig, key, "Kaplan–Meier: the share of runs still tracking", "", png=True)


def fig_profiles(profiles: dict, taus: np.ndarray, metrics: list[str], controllers: list[str], col: dict,
                 dash: dict, key: str, ncols: int = 3) -> F.Fig | None:
    metrics = [m for m in metrics if m in profiles and np.isfinite(profiles[m]).any()]
    if not metrics:
        return None
    ncols = min(ncols, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig = F.new_figure(F.WIDE_WIDTH, 0.8 + 1.6 * nrows, margins=(0.55, 0.15, 0.55, 0.45), hspace=0.6, wspace=0.14)
    axes = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
    for i, m in enumerate(metrics):
        ax = axes[i // ncols, i % ncols]
        ax.set_xscale("log")
        for j, c in enumerate(controllers):
            ax.plot(taus, profiles[m][j], color=col[c], ls=dash[c], lw=1.0, drawstyle="steps-post")
            F.show(ax, taus, profiles[m][j], c)
        F.fit(ax, xlim=(float(taus[0]), float(taus[-1])))
        ax.set_ylim(-0.03, 1.03)
        ax.set_title(m, fontsize=7, loc="left", pad=2)
        if i % ncols == 0:
            ax.set_ylabel("share of blocks")
        if i // ncols == nrows - 1:
            ax.set_xlabel("τ (× the block's best)")
    for j in range(len(metrics), nrows * ncols):
        axes[j // ncols, j % ncols].axis("off")
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=col[c], ls=dash[c], lw=1.2) for c in controllers]
    F.top_legend(fig, None, ncols=min(7, len(controllers)), handles=handles, labels=list(controllers))
    return F.finish(fig, key, "Performance profiles", "", png=True)
