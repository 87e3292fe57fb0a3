"""The report's figure toolkit (matplotlib, object API: no pyplot state, no GUI backend).

Every figure is returned as a :class:`Fig`: SVG (vector) text, or PNG bytes where an SVG
would be huge. Output is deterministic: fixed ``svg.hashsalt``, no dates or software tags.

Axis limits are never left to matplotlib's autoscaling. A plot says which data the axes
must show (:func:`show`: the runs that did not diverge or get lost) and which it draws
only up to where it failed (:func:`draw_failed`: a cross marks the last point drawn);
:func:`fit` then sets the limits from the shown data plus a small margin, so one run
that blew up to 1e9 cannot flatten everyone else's curves. :func:`finish` records each
axes' limits and the shown data's range in ``Fig.axes`` (exported with the figure in
the HTML), which the look-regression test checks.
"""

from __future__ import annotations

import base64
import contextlib
import io
import math
import warnings
from dataclasses import dataclass, field

import matplotlib
import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator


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
    "axes.autolimit_mode": "data",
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
MARGIN = 0.05            # axis padding beyond the shown data, as a share of its span
PALETTE = matplotlib.colormaps["tab10"].colors
#: One dash pattern per controller (with its colour), so curves that lie on top of each other stay apart.
DASHES = ["solid", (0, (5, 2)), (0, (1, 1.4)), (0, (6, 2, 1, 2)), (0, (3, 1.5, 1, 1.5, 1, 1.5)),
          (0, (9, 3)), (0, (2, 3))]
FAIL_MARK = {"marker": "x", "ms": 6, "mew": 1.6, "zorder": 6, "clip_on": False}

SYMBOL = {"x_e": "$x_e$", "y_e": "$y_e$", "theta_e": r"$\theta_e$", "v": "$v$", "omega": r"$\omega$",
          "v_c": "$v_c$", "omega_c": r"$\omega_c$", "tau_1": r"$\tau_1$", "tau_2": r"$\tau_2$",
          "s_1": "$s_1$", "s_2": "$s_2$", "xi_0": r"$\hat\xi_0$", "xi_1": r"$\hat\xi_1$", "xi_2": r"$\hat\xi_2$",
          "d_hat": r"$\hat d$", "d_1": "$d_1$ (force)", "d_2": "$d_2$ (torque)", "e_pos": "$e_{pos}$",
          "v_e": "$v_c - v$", "omega_e": r"$\omega_c - \omega$"}
UNIT = {"x_e": "m", "y_e": "m", "theta_e": "rad", "v": "m/s", "omega": "rad/s", "tau_1": "N·m",
        "tau_2": "N·m", "s_1": "m/s", "s_2": "rad/s", "xi_0": "m/s²", "xi_1": "1/s²", "xi_2": "1/m",
        "d_hat": "m/s²", "d_1": "N", "d_2": "N·m", "e_pos": "m", "v_e": "m/s",
        "omega_e": "rad/s"}  # the xi units are those of core.metrics (xi_*_final)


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
    print_data: bytes | None = None  # a PNG for the PDF instead of the SVG (see scenario_figs)
    axes: list[dict] = field(default_factory=list)  # per axes: limits and the shown data's range (see finish)
    number: str = ""  # "Figure 3", set when the report places it
    overlaps: list[str] = field(default_factory=list)  # texts whose boxes overlap (should be none)
    vector: bytes | None = None  # the figure as a PDF, for a paper (report_figures/KEY.pdf)

    @property
    def uri(self) -> str:
        return f"data:{self.mime};base64,{base64.b64encode(self.data).decode('ascii')}"

    @property
    def filename(self) -> str:
        return f"{self.key}.{'svg' if self.mime.endswith('svg+xml') else 'png'}"

    @property
    def vector_filename(self) -> str:
        return f"{self.key}.pdf"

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


def top_legend(fig: Figure, ax, ncols: int = 4, handles=None, labels=None) -> None:
    """The legend in the top margin, above the axes, so it never hides data."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="upper center", ncols=min(ncols, len(handles)), fontsize=7,
                   bbox_to_anchor=(0.5, 1.0), borderaxespad=0.2, handlelength=2.6, columnspacing=1.2)


PNG_DPI = 130


def _png(fig: Figure, overlaps: list | None = None) -> bytes:
    """An opaque RGB PNG (no alpha channel, which WeasyPrint would split off and re-encode);
    the overlapping texts found on the way go to ``overlaps``."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from PIL import Image

    dpi = fig.dpi
    canvas = FigureCanvasAgg(fig)
    fig.set_dpi(PNG_DPI)
    try:
        canvas.draw()
        if overlaps is not None:
            overlaps.extend(text_overlaps(fig, canvas.get_renderer()))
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
    WeasyPrint does not place right as SVG text. The axes' limits and shown data ranges
    go to ``Fig.axes``.
    """
    meta = axes_meta(fig)
    overlaps: list[str] = []
    with matplotlib.rc_context({**RC, "svg.fonttype": "path" if glyph_paths else RC["svg.fonttype"]}):
        if png:
            out = Fig(key, title, caption, "image/png", _png(fig, overlaps))
        else:
            buf = io.BytesIO()
            fig.savefig(buf, format="svg", metadata={"Date": None, "Creator": None})
            # overlaps from a full Agg draw (the SVG save laid the legend out at 72 dpi): the print PNG's, if any
            out = Fig(key, title, caption, "image/svg+xml", buf.getvalue(),
                      print_data=_png(fig, overlaps) if print_png else None)
            if not print_png:
                from matplotlib.backends.backend_agg import FigureCanvasAgg

                canvas = FigureCanvasAgg(fig)
                canvas.draw()
                overlaps = text_overlaps(fig, canvas.get_renderer())
    out.axes = meta
    out.overlaps = overlaps
    buf = io.BytesIO()  # vector, for a paper; no dates: the same bytes at every render
    fig.savefig(buf, format="pdf", metadata={"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None})
    out.vector = buf.getvalue()
    return out


def colors(labels: list[str]) -> dict[str, tuple]:
    return {c: PALETTE[i % len(PALETTE)] for i, c in enumerate(labels)}


def dashes(labels: list[str]) -> dict[str, object]:
    return {c: DASHES[i % len(DASHES)] for i, c in enumerate(labels)}


def label(col: str) -> str:
    unit = UNIT.get(col)
    return f"{SYMBOL.get(col, col)} ({unit})" if unit else SYMBOL.get(col, col)


def thin(t: np.ndarray, *ys: np.ndarray, n: int | None = None):
    """An evenly strided subset (the last sample kept) for display of smooth signals."""
    n = n or DISPLAY_POINTS
    if not len(t):
        return (t, *ys)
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
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bins (after a divergence)
        return tb, np.nanmin(yb, axis=1), np.nanmax(yb, axis=1), np.nanmean(yb, axis=1)


def short(v: float) -> str:
    """At most ~5 characters: 1.48, 266, 4.6e3, 2.3e-6."""
    if v == 0 or 1e-2 <= abs(v) < 1e4:
        return f"{v:.3g}"
    mant, exp = f"{v:.1e}".split("e")
    return f"{mant}e{int(exp)}"


def few_ticks(ax, nx: int = 5, ny: int = 4) -> None:
    """Fewer ticks than matplotlib's default: as readable, and half the SVG elements to draw."""
    if ax.get_xscale() == "linear":
        ax.xaxis.set_major_locator(MaxNLocator(nx, steps=[1, 2, 2.5, 5, 10]))
    if ax.get_yscale() == "linear":
        ax.yaxis.set_major_locator(MaxNLocator(ny, steps=[1, 2, 2.5, 5, 10]))


# --------------------------------------------------------------------------- limits from the shown data
class _Extent:
    """What one axes must show (finite x and y ranges) and the failed curves drawn on it."""

    def __init__(self):
        self.x = [math.inf, -math.inf]
        self.y = [math.inf, -math.inf]
        self.failed: list[tuple[np.ndarray, np.ndarray, object, str]] = []  # x, y, colour, label
        self.clipped: list[str] = []
        self.names: list[str] = []   # the curves drawn (shown or failed), by name

    def add(self, x, y) -> None:
        for rng, v in ((self.x, x), (self.y, y)):
            v = np.asarray(v, dtype=float)
            v = v[np.isfinite(v)]
            if v.size:
                rng[0] = min(rng[0], float(v.min()))
                rng[1] = max(rng[1], float(v.max()))

    @property
    def empty(self) -> bool:
        return not (self.x[0] <= self.x[1] and self.y[0] <= self.y[1])


def extent(ax) -> _Extent:
    ext = getattr(ax, "wmr_extent", None)
    if ext is None:
        ext = _Extent()
        ax.wmr_extent = ext
    return ext


def show(ax, x, y, name: str | None = None) -> None:
    """Data the axes must show in full (a run that tracked to the end); ``name``: whose curve it is."""
    ext = extent(ax)
    ext.add(x, y)
    if name and name not in ext.names:
        ext.names.append(name)


def draw_failed(ax, x, y, color, name: str, who: str | None = None, **kw) -> None:
    """A run that diverged or was lost: drawn (the caller gives the samples up to the failure), not
    counted in the limits; :func:`fit` puts a cross on its last point inside them."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ax.plot(x, y, color=color, **kw)
    ext = extent(ax)
    ext.failed.append((x, y, color, name))
    if (who or name) not in ext.names:
        ext.names.append(who or name)


def padded(lo: float, hi: float, log: bool = False, margin: float = MARGIN) -> tuple[float, float]:
    """``[lo, hi]`` widened by ``margin`` of its span (of its decades on a log axis)."""
    if log:
        lo, hi = math.log10(lo), math.log10(hi)
    span = hi - lo
    pad = margin * span if span > 0 else max(abs(hi), abs(lo), 1e-12 if not log else 0.05) * margin
    lo, hi = lo - pad, hi + pad
    return (10 ** lo, 10 ** hi) if log else (lo, hi)


def fit(ax, equal: bool = False, xlim=None) -> None:
    """Set the limits from the shown data (else, when every curve failed, from the central 98 %
    of the failed ones' samples), then mark each failed curve's last point inside them."""
    ext = extent(ax)
    logx, logy = ax.get_xscale() == "log", ax.get_yscale() == "log"
    if ext.empty and ext.failed:
        xs = np.concatenate([f[0] for f in ext.failed])
        ys = np.concatenate([f[1] for f in ext.failed])
        ok = np.isfinite(xs) & np.isfinite(ys) & ((xs > 0) if logx else True) & ((ys > 0) if logy else True)
        if ok.any():
            ext.x = [float(np.min(xs[ok])), float(np.max(xs[ok]))]
            lo, hi = np.percentile(ys[ok], [1, 99])
            ext.y = [float(lo), float(hi)]
            ext.clipped.append("every curve failed: limits from the central 98 % of the samples drawn")
    if ext.empty:
        return
    x0, x1 = xlim if xlim is not None else padded(*ext.x, log=logx)
    y0, y1 = padded(*ext.y, log=logy)
    if equal:  # the same scale on both axes; the box, not the data range, adapts
        ax.set_aspect("equal", adjustable="box")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    for x, y, color, name in ext.failed:
        inside = np.isfinite(x) & np.isfinite(y) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)
        if not inside.any():
            ext.clipped.append(f"{name}: outside the axes")
            continue
        i = int(np.flatnonzero(inside)[-1])
        ax.plot([x[i]], [y[i]], color=color, **FAIL_MARK)
        if i < len(x) - 1:
            ext.clipped.append(f"{name}: leaves the axes after x = {x[i]:.4g}")


def axes_meta(fig: Figure) -> list[dict]:
    """Each fitted axes: its limits, scale, and the range of the data it must show."""
    out = []
    for i, ax in enumerate(fig.axes):
        ext = getattr(ax, "wmr_extent", None)
        if ext is None or ext.empty:
            continue
        out.append({"axes": i, "ylabel": ax.get_ylabel(), "xscale": ax.get_xscale(), "yscale": ax.get_yscale(),
                    "xlim": [float(v) for v in ax.get_xlim()], "ylim": [float(v) for v in ax.get_ylim()],
                    "xdata": list(ext.x), "ydata": list(ext.y), "failed": len(ext.failed),
                    "clipped": list(ext.clipped), "series": list(ext.names), "title": ax.get_title(loc="left")})
    return out


def _drawn_texts(fig: Figure):
    """The texts matplotlib draws: tick labels only of ticks inside the view, every other visible text."""
    from matplotlib.text import Text

    ticks, skip = [], set()
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            tol = 1e-9 * max(abs(lo), abs(hi), 1e-300)
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                for lab in (tick.label1, tick.label2):
                    skip.add(id(lab))
                    if tick.get_visible() and lab.get_visible() and lo - tol <= tick.get_loc() <= hi + tol:
                        ticks.append(lab)
    others = [t for t in fig.findobj(Text) if id(t) not in skip and t.get_visible()]
    return ticks + others


def text_overlaps(fig: Figure, renderer) -> list[str]:
    """Pairs of drawn texts of ``fig`` whose boxes overlap (tick labels, labels, titles, legends)."""
    boxes = []
    for t in _drawn_texts(fig):
        if not t.get_text().strip() or t.get_alpha() == 0:
            continue
        try:
            bb = t.get_window_extent(renderer)
        except (RuntimeError, ValueError):  # pragma: no cover - a text without a position
            continue
        if bb.width > 0 and bb.height > 0 and np.isfinite([bb.x0, bb.y0, bb.x1, bb.y1]).all():
            boxes.append((t.get_text(), bb.shrunk(0.9, 0.8)))   # a little slack: glyph boxes have margins
    out = []
    for i, (a, ba) in enumerate(boxes):
        for b, bb in boxes[i + 1:]:
            if ba.overlaps(bb):
                out.append(f"{a!r} / {b!r}")
    return out
