"""The report's figures (matplotlib, object API: no pyplot state, no GUI backend).

Every figure is returned as a :class:`Fig`: SVG (vector) text, or PNG bytes where an SVG
would be huge. Output is deterministic: fixed ``svg.hashsalt``, no dates or software tags.
Long full-rate signals are thinned for display (an evenly strided subset, or the min/max
envelope per bin for the torques, so chattering still shows as a band); the zoom windows
are drawn at the full control rate.
"""

from __future__ import annotations

import base64
import contextlib
import io
import math
from dataclasses import dataclass

import matplotlib
import numpy as np
import pandas as pd
from matplotlib.colors import LogNorm, Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from ..core.status import COMPLETE


def metric_units() -> dict[str, str]:
    # imported when needed: the figure workers do without scipy (which core.metrics imports)
    from ..core.metrics import METRIC_UNITS

    return METRIC_UNITS

RC = {
    "svg.hashsalt": "wmr_exp-report",
    "svg.fonttype": "none",        # real text: small files, searchable in the PDF
    "font.family": "DejaVu Sans",
    "font.size": 8.5,
    "axes.titlesize": 9,
    "axes.labelsize": 8.5,
    "legend.fontsize": 7.5,
    "xtick.labelsize": 7.5,
    "ytick.labelsize": 7.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "grid.linewidth": 0.5,
    "lines.linewidth": 1.0,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "path.simplify": True,
    "path.simplify_threshold": 0.5,
    "agg.path.chunksize": 20000,
    "figure.dpi": 100,
    "savefig.dpi": 100,
    "legend.frameon": False,
}
HALF_WIDTH = 6.4         # inches: every figure shown in a half-width slot has this width (same text scale)
WIDE_WIDTH = 10.0
DISPLAY_POINTS = 500     # points per line of a full-horizon plot
ZOOM_SECONDS = 0.05      # full-rate torque window
PALETTE = matplotlib.colormaps["tab10"].colors

SYMBOL = {"x_e": "$x_e$", "y_e": "$y_e$", "theta_e": r"$\theta_e$", "v": "$v$", "omega": r"$\omega$",
          "v_c": "$v_c$", "omega_c": r"$\omega_c$", "tau_1": r"$\tau_1$", "tau_2": r"$\tau_2$",
          "s_1": "$s_1$", "s_2": "$s_2$", "xi_0": r"$\hat\xi_0$", "xi_1": r"$\hat\xi_1$", "xi_2": r"$\hat\xi_2$",
          "d_1": "$d_1$ (force)", "d_2": "$d_2$ (torque)"}
UNIT = {"x_e": "m", "y_e": "m", "theta_e": "rad", "v": "m/s", "omega": "rad/s", "tau_1": "N·m",
        "tau_2": "N·m", "s_1": "m/s", "s_2": "rad/s", "xi_0": "m/s²", "xi_1": "1/s²", "xi_2": "1/m",
        "d_1": "N", "d_2": "N·m"}  # the xi units are those of wmr_exp.core.metrics.METRIC_UNITS (xi_*_final)


@contextlib.contextmanager
def style():
    """matplotlib's built-in defaults plus RC, whatever the caller's rcParams (same bytes everywhere)."""
    import matplotlib.style

    with matplotlib.style.context("default"), matplotlib.rc_context(RC):
        yield


@dataclass
class Fig:
    key: str
    title: str
    caption: str
    mime: str       # image/svg+xml or image/png
    data: bytes
    note: str = ""  # a line under the caption (which run it shows)
    print_data: bytes | None = None  # a PNG for the PDF instead of the SVG (see scenario_figures)

    @property
    def uri(self) -> str:
        return f"data:{self.mime};base64,{base64.b64encode(self.data).decode('ascii')}"

    @property
    def filename(self) -> str:
        return f"{self.key}.{'svg' if self.mime.endswith('svg+xml') else 'png'}"

    @property
    def print_filename(self) -> str:
        return f"{self.key}.print.png" if self.print_data is not None else self.filename

    @property
    def size_kb(self) -> float:
        return len(self.data) / 1024


def new_figure(w: float, h: float, margins=None, hspace: float = 0.12, wspace: float = 0.25) -> Figure:
    """A figure; with ``margins`` (left, right, top, bottom in inches) a fixed layout, else
    matplotlib's constrained layout (twice the drawing cost: kept for the few sweep-level figures)."""
    if margins is None:
        return Figure(figsize=(w, h), layout="constrained")
    fig = Figure(figsize=(w, h))
    left, right, top, bottom = margins
    fig.subplots_adjust(left=left / w, right=1 - right / w, top=1 - top / h, bottom=bottom / h,
                        hspace=hspace, wspace=wspace)
    return fig


def top_legend(fig: Figure, ax, ncols: int = 4) -> None:
    """The legend in the top margin, above the axes, so it never hides data."""
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper center", ncols=min(ncols, len(handles)), fontsize=7,
                   bbox_to_anchor=(0.5, 1.0), borderaxespad=0.2, handlelength=1.8, columnspacing=1.2)


PNG_DPI = 130


def _png(fig: Figure) -> bytes:
    """An opaque RGB PNG (no alpha channel, which WeasyPrint would split off and re-encode)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    dpi = fig.dpi
    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(PNG_DPI)
    try:
        canvas.draw()
        img = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy(), "RGB")
    finally:
        fig.set_dpi(dpi)
    buf = io.BytesIO()
    img.save(buf, format="png", compress_level=4)
    return buf.getvalue()


def finish(fig: Figure, key: str, title: str, caption: str, png: bool = False, print_png: bool = False,
           glyph_paths: bool = False) -> Fig:
    """Save ``fig``: SVG (or PNG with ``png``); ``print_png`` adds a PNG copy for the PDF.

    ``glyph_paths``: text as outlines in the SVG, for figures with accents (ξ̂), which
    WeasyPrint does not place right as SVG text.
    """
    with matplotlib.rc_context({**RC, "svg.fonttype": "path" if glyph_paths else RC["svg.fonttype"]}):
        if png:
            return Fig(key, title, caption, "image/png", _png(fig))
        buf = io.BytesIO()
        fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
        return Fig(key, title, caption, "image/svg+xml", buf.getvalue(),
                   print_data=_png(fig) if print_png else None)


def colors(labels: list[str]) -> dict[str, tuple]:
    return {c: PALETTE[i % len(PALETTE)] for i, c in enumerate(labels)}


def label(col: str) -> str:
    unit = UNIT.get(col)
    return f"{SYMBOL.get(col, col)} ({unit})" if unit else SYMBOL.get(col, col)


def thin(t: np.ndarray, *ys: np.ndarray, n: int | None = None):
    """An evenly strided subset (the last sample kept) for display of smooth signals."""
    n = n or DISPLAY_POINTS
    step = max(1, int(math.ceil(len(t) / n)))
    idx = np.arange(0, len(t), step)
    if idx[-1] != len(t) - 1:
        idx = np.append(idx, len(t) - 1)
    return (t[idx], *(y[idx] for y in ys))


def envelope(t: np.ndarray, y: np.ndarray, n: int | None = None):
    """Per-bin min and max (so a chattering signal shows as a band) and the bin mean."""
    n = n or DISPLAY_POINTS // 2
    k = max(1, len(t) // n)
    m = (len(t) // k) * k
    tb = t[:m].reshape(-1, k)[:, 0]
    yb = y[:m].reshape(-1, k)
    with np.errstate(all="ignore"):
        return tb, np.nanmin(yb, axis=1), np.nanmax(yb, axis=1), np.nanmean(yb, axis=1)


def short(v: float) -> str:
    """At most ~5 characters: 1.48, 266, 4.6e3, 2.3e-6."""
    if v == 0 or 1e-2 <= abs(v) < 1e4:
        return f"{v:.3g}"
    mant, exp = f"{v:.1e}".split("e")
    return f"{mant}e{int(exp)}"


def few_ticks(ax, nx: int = 5, ny: int = 4) -> None:
    """Fewer ticks than matplotlib's default: as readable, and half the SVG elements to draw."""
    ax.xaxis.set_major_locator(MaxNLocator(nx, steps=[1, 2, 2.5, 5, 10]))
    ax.yaxis.set_major_locator(MaxNLocator(ny, steps=[1, 2, 2.5, 5, 10]))


def _legend(ax, **kw):
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(handles, labels, **kw)


# --------------------------------------------------------------------------- per scenario
def _shown(series: dict[str, pd.DataFrame], col: str) -> dict[str, pd.DataFrame]:
    return {c: s for c, s in series.items() if np.isfinite(s[col].to_numpy()).any()}


def fig_xy(series, col, key, caption, print_png=False):
    fig = new_figure(HALF_WIDTH, 5.2, margins=(0.65, 0.15, 0.5, 0.45))
    ax = fig.add_subplot()
    first = next(iter(series.values()))
    ref = max(series.values(), key=len)
    _, xr, yr = thin(ref["t"].to_numpy(), ref["x_ref"].to_numpy(), ref["y_ref"].to_numpy())
    ax.plot(xr, yr, color="black", lw=1.6, ls="--", label="reference", zorder=1)
    for c, s in series.items():
        _, x, y = thin(s["t"].to_numpy(), s["x"].to_numpy(), s["y"].to_numpy())
        ax.plot(x, y, color=col[c], label=c, lw=1.1)
        ax.plot(x[:1], y[:1], "o", color=col[c], ms=3)
    ax.plot(first["x_ref"].iloc[:1], first["y_ref"].iloc[:1], "s", color="black", ms=3, label="start (ref.)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    few_ticks(ax, 6, 6)
    ax.set_aspect("equal", adjustable="datalim")
    top_legend(fig, ax, ncols=4)
    return finish(fig, key, "XY paths", caption, print_png=print_png)


def fig_lines(series, col, cols, key, title, caption, commands=None, height=1.45, print_png=False,
              glyph_paths=False):
    h = 0.85 + height * len(cols)
    fig = new_figure(HALF_WIDTH, h, margins=(0.8, 0.15, 0.42, 0.42))
    axes = fig.subplots(len(cols), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, cols):
        for c, s in series.items():
            t, y = thin(s["t"].to_numpy(), s[name].to_numpy())
            ax.plot(t, y, color=col[c], label=c)
            if commands and name in commands:
                t, yc = thin(s["t"].to_numpy(), s[commands[name]].to_numpy())
                ax.plot(t, yc, color=col[c], ls=(0, (3, 2)), lw=0.8, alpha=0.9)
        ax.set_ylabel(label(name))
        few_ticks(ax)
    if commands:
        axes[0].plot([], [], color="gray", ls=(0, (3, 2)), lw=0.8, label="command (dashed)")
    axes[-1].set_xlabel("t (s)")
    fig.align_ylabels(axes)
    top_legend(fig, axes[0], ncols=6)
    return finish(fig, key, title, caption, print_png=print_png, glyph_paths=glyph_paths)


def zoom_window(t: np.ndarray) -> tuple[float, float]:
    """A short full-rate window in the settled part (from 75 % of the horizon)."""
    t0 = t[0] + 0.75 * (t[-1] - t[0])
    return t0, min(t[-1], t0 + ZOOM_SECONDS)


def fig_torques(series, col, key, caption, png: bool = True):
    fig = new_figure(HALF_WIDTH, 4.1, margins=(0.8, 0.12, 0.55, 0.42), wspace=0.28)
    axes = fig.subplots(2, 2, sharex="col", width_ratios=[2.2, 1], squeeze=False)
    longest = max(series.values(), key=len)["t"].to_numpy()
    a, b = zoom_window(longest)
    for r, name in enumerate(("tau_1", "tau_2")):
        full, zoom = axes[r, 0], axes[r, 1]
        for c, s in series.items():
            t, y = s["t"].to_numpy(), s[name].to_numpy()
            tb, lo, hi, mean = envelope(t, y)
            full.fill_between(tb, lo, hi, color=col[c], alpha=0.25, lw=0)
            full.plot(tb, mean, color=col[c], lw=0.8, label=c)
            sel = (t >= a) & (t <= b)
            zoom.plot(t[sel], y[sel], color=col[c], lw=0.7, drawstyle="steps-post")
        full.axvspan(a, b, color="0.5", alpha=0.2, lw=0)
        full.set_ylabel(label(name))
        few_ticks(full)
        few_ticks(zoom, nx=3)
        if r == 0:
            zoom.set_title(f"{a:.2f}–{b:.2f} s, full rate", fontsize=7.5, pad=3)
    axes[1, 0].set_xlabel("t (s)")
    axes[1, 1].set_xlabel("t (s)")
    fig.align_ylabels(axes[:, 0])
    top_legend(fig, axes[0, 0], ncols=6)
    return finish(fig, key, "Wheel torques", caption, png=png)


def scenario_figures(scenario: str, series: dict[str, pd.DataFrame], col: dict, slug: str,
                     shown: str, print_png: bool = False) -> list[Fig]:
    """The per-run figures of one scenario from its representative runs (one a controller).

    ``print_png``: also a PNG of each for the PDF. WeasyPrint takes ~0.1 s to draw one of
    these SVGs, which with many scenarios (7 figures each) is most of the PDF's time; the
    caller asks for PNGs then. Sweep-level and paper figures are always vector.
    """
    pp = {"print_png": print_png}
    figs = [fig_xy(series, col, f"{slug}-xy", f"Reference and robot paths ({shown}); dots mark the start.", **pp),
            fig_lines(series, col, ["x_e", "y_e", "theta_e"], f"{slug}-err", "Tracking errors",
                      f"Tracking errors (6) against time ({shown}); θ_e wrapped to (−π, π].", **pp),
            fig_lines(series, col, ["v", "omega"], f"{slug}-vel", "Velocities and commands",
                      f"Velocities μ (solid) and the outer loop's commands μ_c (dashed) ({shown}).",
                      commands={"v": "v_c", "omega": "omega_c"}, height=1.6, **pp)]
    figs.append(fig_torques(series, col, f"{slug}-tau",
                            f"Wheel torques ({shown}). Left: min–max band per bin and the bin mean over the "
                            f"horizon; right: the shaded window at full rate, which shows the chattering."))
    sl = _shown(series, "s_1")
    if sl:
        missing = [c for c in series if c not in sl]
        figs.append(fig_lines(sl, col, ["s_1", "s_2"], f"{slug}-s", "Sliding variables",
                              f"Sliding variables s ({shown})."
                              + (f" No sliding surface: {', '.join(missing)}." if missing else ""), **pp))
    gains = {c: s for c, s in series.items()
             if np.nanmax(np.abs(s[["xi_0", "xi_1", "xi_2"]].to_numpy()), initial=0.0) > 0}
    if gains:
        missing = [c for c in series if c not in gains]
        figs.append(fig_lines(gains, col, ["xi_0", "xi_1", "xi_2"], f"{slug}-xi", "Adaptive gains",
                              f"Adaptive estimates ξ̂ ({shown})."
                              + (f" ξ̂ stays 0 for {', '.join(missing)}." if missing else ""),
                              height=1.2, glyph_paths=True, **pp))
    quiet = all(np.nanmax(np.abs(s[["d_1", "d_2"]].to_numpy()), initial=0.0) == 0 for s in series.values())
    figs.append(fig_lines(series, col, ["d_1", "d_2"], f"{slug}-d", "Disturbance",
                          f"Disturbance applied to the plant, incl. friction ({shown})."
                          + (" None is applied in this scenario (d ≡ 0)." if quiet else ""), height=1.2, **pp))
    return figs


# --------------------------------------------------------------------------- whole sweep
#: Above this many runs the boxplots' outliers make an SVG that WeasyPrint draws slowly (~1 s
#: per 1,000 markers): the PDF then gets a PNG copy (the HTML keeps the SVG).
BOX_PRINT_PNG_RUNS = 300


def fig_boxplots(df: pd.DataFrame, controllers: list[str], metrics, col) -> Fig | None:
    ok = df[df["status"].isin(COMPLETE)]
    if ok.empty:
        return None
    ncol = 3
    nrow = int(math.ceil(len(metrics) / ncol))
    fig = new_figure(WIDE_WIDTH, 0.3 + 2.6 * nrow, margins=(0.65, 0.15, 0.3, 0.85), hspace=0.62, wspace=0.28)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    for ax, m in zip(axes, metrics):
        data, names, dropped = [], [], 0
        for c in controllers:
            v = ok.loc[ok["controller_label"] == c, m].to_numpy(dtype=float)
            dropped += int((~np.isfinite(v) & ~np.isnan(v)).sum())
            v = v[np.isfinite(v)]
            if v.size:
                data.append(v)
                names.append(c)
        if not data:
            ax.set_title(f"{m}: no finite values")
            ax.set_axis_off()
            continue
        bp = ax.boxplot(data, tick_labels=names, patch_artist=True, widths=0.6,
                        medianprops={"color": "black", "lw": 1}, flierprops={"ms": 2.5, "alpha": 0.6})
        for patch, c in zip(bp["boxes"], names):
            patch.set_facecolor(col[c])
            patch.set_alpha(0.55)
        allv = np.concatenate(data)
        if np.all(allv > 0) and allv.max() / allv.min() > 100:
            ax.set_yscale("log")
        ax.set_title(f"{m} ({metric_units().get(m, '')})" + (f", {dropped} never" if dropped else ""))
        ax.tick_params(axis="x", labelrotation=35, labelsize=6.5)
        for lab in ax.get_xticklabels():
            lab.set_horizontalalignment("right")
    for ax in axes[len(metrics):]:
        ax.set_axis_off()
    return finish(fig, "boxplots", "Main metrics by controller",
                  "Boxplots over every run that reached its horizon (status ok or lost; all scenarios and seeds) of each controller; "
                  "log scale where the values span more than two decades; 'never' (∞) values left out.",
                  print_png=len(df) > BOX_PRINT_PNG_RUNS)


def fig_heatmap(df: pd.DataFrame, controllers: list[str], columns: list[str], column_key: str, metric: str,
                key: str) -> Fig:
    ok = df[df["status"].isin(COMPLETE)]
    table = (ok.groupby(["controller_label", column_key])[metric].mean()
             .unstack(column_key).reindex(index=controllers, columns=columns))
    vals = table.to_numpy(dtype=float)
    fig = new_figure(HALF_WIDTH, 1.6 + 0.34 * len(controllers), margins=(1.1, 0.05, 0.15, 1.15))
    ax = fig.add_subplot()
    fin = vals[np.isfinite(vals)]
    norm = (LogNorm(fin.min(), fin.max()) if fin.size and fin.min() > 0 and fin.max() / fin.min() > 10
            else Normalize(fin.min() if fin.size else 0, fin.max() if fin.size else 1))
    shown = np.where(np.isfinite(vals), vals, np.nan)
    im = ax.imshow(np.ma.masked_invalid(shown), aspect="auto", cmap="viridis", norm=norm)
    ax.set_xticks(range(len(columns)), columns, rotation=35, ha="right", fontsize=7)
    ax.set_yticks(range(len(controllers)), controllers, fontsize=7)
    ax.grid(False)
    for i in range(vals.shape[0]):
        for j in range(vals.shape[1]):
            v = vals[i, j]
            text = "–" if np.isnan(v) else ("∞" if np.isinf(v) else short(v))
            light = np.isfinite(v) and norm(v) < 0.5
            ax.text(j, i, text, ha="center", va="center", fontsize=6.5, color="white" if light else "black")
    cbar = fig.colorbar(im, ax=ax, shrink=0.95, pad=0.02, label=f"{metric} ({metric_units().get(metric, '')})")
    if isinstance(norm, Normalize) and not isinstance(norm, LogNorm):
        cbar.formatter.set_useOffset(False)
    ax.set_xlabel(column_key)
    return finish(fig, key, f"{metric} by controller × {column_key}",
                  f"Mean of {metric} over seeds (and over any other swept key) of the finished runs, "
                  f"per controller and {column_key}; – none finished, ∞ never.")
