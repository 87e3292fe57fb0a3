"""The per-scenario figures of the appendices: one representative run per controller.

Rules every figure here follows (issue 11):

* a run that diverged is drawn up to its divergence, one that was lost (finite but off the
  track) in full; neither sets the axis limits (:func:`figures.fit`), and a cross marks the
  last point of each inside the axes;
* no panel of an identically zero signal (no d figure without a disturbance, no ξ̂ of a
  controller without adaptation, no s of a controller without a surface);
* a shared column a loop declares it fills (``d_hat``, ``xi_*``: the record ``wmr_exp.loops`` of
  its series) is drawn for that loop, and the signals a loop declares of its own get a figure,
  one panel a signal in its declared unit;
* every controller has its own colour *and* dash pattern, and curves that coincide are
  named in the caption;
* sliding variables are compared only between controllers with the same surface.

Long full-rate signals are thinned for display (an evenly strided subset, or the min/max
envelope per bin for the torques, so chattering still shows as a band); the zoom windows
are drawn at the full control rate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import figures as F

ZOOM_SECONDS = 0.05      # full-rate torque window
COINCIDE = 1e-3          # curves closer than this share of the panel's span are "the same"
MAX_OWN_PANELS = 8       # panels of the loops' own signals in one figure


@dataclass
class Run:
    """One representative run as the figures need it."""

    controller: str
    seed: int
    series: pd.DataFrame
    status: str = "ok"
    t_fail: float = math.inf   # t_diverge: when it diverged or was lost
    loops: dict = field(default_factory=dict)  # what its loops log (io.run_files.read_loop_outputs)

    def declares(self, col: str) -> bool:
        """Whether its loops fill the shared column ``col``; without their record, whether ``col``
        is finite and not identically zero."""
        if self.loops:
            return any(col in rec["columns"] for rec in self.loops.values())
        y = self.series[col].to_numpy()
        return bool(np.isfinite(y).any() and np.nanmax(np.abs(y), initial=0.0) > 0)

    def signals(self) -> list[tuple[str, str, str]]:
        """(name, unit, loop name) of the signals its loops declare of their own, drawn if in its series."""
        recs = [self.loops[part] for part in ("outer", "inner") if part in self.loops]  # the series' order
        return [(g["name"], g["unit"], rec["name"]) for rec in recs for g in rec["signals"] if g["name"] in self.series]

    @property
    def failed(self) -> bool:
        return self.status in ("diverged", "lost")

    def tag(self) -> str:
        if self.status == "diverged":
            return f"{self.controller} (diverged at {self.t_fail:.3g} s)"
        if self.status == "lost":
            return f"{self.controller} (lost from {self.t_fail:.3g} s)"
        return self.controller


@dataclass
class Look:
    """How each controller is drawn, and which sliding surface it has (None: none)."""

    color: dict[str, tuple]
    dash: dict[str, object]
    surface: dict[str, str | None] = field(default_factory=dict)

    def kw(self, c: str, **extra) -> dict:
        return {"color": self.color[c], "ls": self.dash[c], **extra}


# --------------------------------------------------------------------------- helpers
def _zero(runs: list[Run], col: str) -> bool:
    return all(np.nanmax(np.abs(r.series[col].to_numpy()), initial=0.0) == 0 for r in runs)


def _finite(runs: list[Run], col: str) -> list[Run]:
    return [r for r in runs if np.isfinite(r.series[col].to_numpy()).any()]


def _curve(ax, run: Run, t: np.ndarray, y: np.ndarray, look: Look, **kw) -> None:
    t, y = F.thin(t, y)
    style = look.kw(run.controller, **kw)
    if run.failed:
        F.draw_failed(ax, t, y, style.pop("color"), run.tag(), who=run.controller, **style)
    else:
        ax.plot(t, y, **style)
        F.show(ax, t, y, run.controller)


def coinciding(runs: list[Run], cols: list[str]) -> list[list[str]]:
    """Groups of controllers whose curves in ``cols`` agree within COINCIDE of the panel span."""
    groups: list[list[str]] = []
    ok = [r for r in runs if not r.failed]
    for i, a in enumerate(ok):
        for b in ok[i + 1:]:
            n = min(len(a.series), len(b.series))
            same = True
            for c in cols:
                ya, yb = a.series[c].to_numpy()[:n], b.series[c].to_numpy()[:n]
                span = np.nanmax(np.abs(np.concatenate([ya, yb])), initial=0.0)
                if not (np.isfinite(ya).all() and np.isfinite(yb).all()) or \
                        np.max(np.abs(ya - yb), initial=0.0) > COINCIDE * max(span, 1e-12):
                    same = False
                    break
            if same:
                for g in groups:
                    if a.controller in g or b.controller in g:
                        g.extend(x for x in (a.controller, b.controller) if x not in g)
                        break
                else:
                    groups.append([a.controller, b.controller])
    return groups


def _coincide_note(runs, cols) -> str:
    groups = coinciding(runs, cols)
    if not groups:
        return ""
    return " Coinciding curves (within 0.1 % of the span, told apart by their dash pattern): " + \
        "; ".join(" = ".join(g) for g in groups) + "."


def _fail_note(runs: list[Run]) -> str:
    bad = [r for r in runs if r.failed]
    if not bad:
        return ""
    return (" × marks the last point inside the axes of " + ", ".join(r.tag() for r in bad)
            + "; the axes are those of the runs that kept tracking.")


def _legend(fig, runs: list[Run], look: Look, extra=()) -> None:
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], lw=1.2, **look.kw(r.controller)) for r in runs]
    labels = [r.tag() for r in runs]
    for h, lab in extra:
        handles.append(h)
        labels.append(lab)
    F.top_legend(fig, None, ncols=3, handles=handles, labels=labels)


# --------------------------------------------------------------------------- figures
def fig_xy(runs: list[Run], look: Look, key: str, shown: str):
    from matplotlib.lines import Line2D

    fig = F.new_figure(F.HALF_WIDTH, 5.2, margins=(0.65, 0.15, 0.7, 0.45))
    ax = fig.add_subplot()
    ref = max((r.series for r in runs), key=len)
    _, xr, yr = F.thin(ref["t"].to_numpy(), ref["x_ref"].to_numpy(), ref["y_ref"].to_numpy())
    ax.plot(xr, yr, color="black", lw=1.8, ls=(0, (4, 2)), zorder=1, alpha=0.7)
    F.show(ax, xr, yr)
    for r in runs:
        s = r.series
        x, y = s["x"].to_numpy(), s["y"].to_numpy()
        _curve(ax, r, x, y, look, lw=1.1)
        ax.plot(x[:1], y[:1], "o", color=look.color[r.controller], ms=3)
    ax.plot(ref["x_ref"].iloc[:1], ref["y_ref"].iloc[:1], "s", color="black", ms=3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    F.fit(ax, equal=True)
    F.few_ticks(ax, 6, 6)
    _legend(fig, runs, look, extra=[(Line2D([], [], color="black", lw=1.8, ls=(0, (4, 2))), "reference")])
    cap = (f"Reference and robot paths ({shown}); dots mark the start, equal scales."
           + _fail_note(runs) + _coincide_note(runs, ["x", "y"]))
    return F.finish(fig, key, "Paths", cap, png=True)


def fig_lines(runs: list[Run], look: Look, cols: list[str], key: str, title: str, caption: str,
              height=1.45, transforms=None):
    """One panel per column (identically zero columns left out, and said so)."""
    transforms = transforms or {}

    def values(r, c):
        return transforms[c](r.series) if c in transforms else r.series[c].to_numpy()

    zero = [c for c in cols if all(np.nanmax(np.abs(values(r, c)), initial=0.0) == 0 for r in runs)]
    cols = [c for c in cols if c not in zero]
    if not cols:
        return None
    h = 1.0 + height * len(cols)
    fig = F.new_figure(F.HALF_WIDTH, h, margins=(0.8, 0.15, 0.62, 0.42))
    axes = fig.subplots(len(cols), 1, sharex=True, squeeze=False)[:, 0]
    for ax, name in zip(axes, cols):
        for r in runs:
            _curve(ax, r, r.series["t"].to_numpy(), values(r, name), look)
        ax.set_ylabel(F.label(name))
    t_end = max(float(r.series["t"].iloc[-1]) for r in runs)
    t_0 = min(float(r.series["t"].iloc[0]) for r in runs)
    for ax in axes:
        F.fit(ax, xlim=(t_0, t_end))
        F.few_ticks(ax)
    axes[-1].set_xlabel("t (s)")
    fig.align_ylabels(axes)
    _legend(fig, runs, look)
    if zero:
        caption += " Identically zero, not drawn: " + ", ".join(F.SYMBOL.get(c, c).strip("$") for c in zero) + "."
    caption += _fail_note(runs)
    if not transforms:
        caption += _coincide_note(runs, cols)
    return F.finish(fig, key, title, caption, png=True)


def fig_signals(runs: list[Run], look: Look, key: str, shown: str):
    """One panel per signal the runs' loops declare of their own (at most MAX_OWN_PANELS), in its
    declared unit, with the runs whose loops log it; None when no loop declares any."""
    declared: dict[str, tuple[str, list[str]]] = {}
    for r in runs:
        for name, unit, loop in r.signals():
            u, loops = declared.setdefault(name, (unit, []))
            if loop not in loops:
                loops.append(loop)
    drawn = {n: d for n, d in declared.items()
             if any(np.isfinite(r.series[n].to_numpy()).any() for r in runs if n in r.series)}
    if not drawn:
        return None
    names = list(drawn)[:MAX_OWN_PANELS]
    fig = F.new_figure(F.HALF_WIDTH, 1.0 + 1.3 * len(names), margins=(0.8, 0.15, 0.62, 0.42))
    axes = fig.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    with_any = [r for r in runs if any(n in r.series for n in names)]
    for ax, name in zip(axes, names):
        for r in with_any:
            if name in r.series:
                _curve(ax, r, r.series["t"].to_numpy(), r.series[name].to_numpy(), look)
        ax.set_ylabel(f"{name} ({drawn[name][0]})", fontsize=6.5)
        F.fit(ax)
        F.few_ticks(ax)
    axes[-1].set_xlabel("t (s)")
    fig.align_ylabels(axes)
    _legend(fig, with_any, look)
    caption = (f"Signals the loops declare of their own ({shown}), in their declared units: "
               + "; ".join(f"{n} ({', '.join(drawn[n][1])})" for n in names) + ".")
    if len(drawn) > len(names):
        caption += f" {len(drawn) - len(names)} more in the runs' timeseries.parquet, not drawn."
    if set(declared) - set(drawn):
        caption += " Never finite, not drawn: " + ", ".join(sorted(set(declared) - set(drawn))) + "."
    return F.finish(fig, key, "Loops' own signals", caption + _fail_note(with_any), png=True)


def zoom_window(t: np.ndarray) -> tuple[float, float]:
    """A short full-rate window in the settled part (from 75 % of the horizon)."""
    t0 = t[0] + 0.75 * (t[-1] - t[0])
    return t0, min(t[-1], t0 + ZOOM_SECONDS)


def fig_torques(runs: list[Run], look: Look, key: str, shown: str):
    fig = F.new_figure(F.HALF_WIDTH, 4.3, margins=(0.8, 0.12, 0.75, 0.42), wspace=0.32)
    axes = fig.subplots(2, 2, sharex="col", width_ratios=[2.2, 1], squeeze=False)
    ok = [r for r in runs if not r.failed] or runs
    longest = max((r.series for r in ok), key=len)["t"].to_numpy()
    a, b = zoom_window(longest)
    t_end = max(float(r.series["t"].iloc[-1]) for r in runs)
    for row, name in enumerate(("tau_1", "tau_2")):
        full, zoom = axes[row, 0], axes[row, 1]
        for r in runs:
            t, y = r.series["t"].to_numpy(), r.series[name].to_numpy()
            tb, lo, hi, mean = F.envelope(t, y)
            c = look.color[r.controller]
            if r.failed:
                F.draw_failed(full, tb, mean, c, r.tag(), who=r.controller, ls=look.dash[r.controller], lw=0.8)
            else:
                full.fill_between(tb, lo, hi, color=c, alpha=0.22, lw=0)
                full.plot(tb, mean, color=c, ls=look.dash[r.controller], lw=0.8)
                F.show(full, tb, lo, r.controller)
                F.show(full, tb, hi)
            sel = (t >= a) & (t <= b)
            if sel.any():
                if r.failed:
                    F.draw_failed(zoom, t[sel], y[sel], c, r.tag(), who=r.controller, lw=0.7,
                                  drawstyle="steps-post")
                else:
                    zoom.plot(t[sel], y[sel], color=c, lw=0.7, drawstyle="steps-post")
                    F.show(zoom, t[sel], y[sel], r.controller)
        full.axvspan(a, b, color="0.5", alpha=0.2, lw=0)
        full.set_ylabel(F.label(name))
        F.fit(full, xlim=(float(longest[0]), t_end))
        F.fit(zoom, xlim=(a, b))
        F.few_ticks(full)
        F.few_ticks(zoom, nx=3)
        if row == 0:
            zoom.set_title(f"{a:.2f}–{b:.2f} s, full rate", fontsize=7.5, pad=3)
    axes[1, 0].set_xlabel("t (s)")
    axes[1, 1].set_xlabel("t (s)")
    fig.align_ylabels(axes[:, 0])
    _legend(fig, runs, look)
    cap = (f"Wheel torques ({shown}). Left: min–max band per bin and the bin mean over the horizon; right: the "
           f"shaded window at full rate, which shows the chattering." + _fail_note(runs))
    return F.finish(fig, key, "Wheel torques", cap, png=True)


def fig_sliding(runs: list[Run], look: Look, key: str, shown: str):
    """s_1, s_2 per surface: one row of panels per group of controllers that share a surface."""
    groups: dict[str, list[Run]] = {}
    for r in _finite(runs, "s_1"):
        surf = look.surface.get(r.controller)
        if surf:
            groups.setdefault(surf, []).append(r)
    groups = {k: g for k, g in groups.items() if not (_zero(g, "s_1") and _zero(g, "s_2"))}
    if not groups:
        return None
    n = len(groups)
    fig = F.new_figure(F.HALF_WIDTH, 0.95 + 1.75 * n, margins=(0.8, 0.15, 0.62, 0.42), hspace=0.55, wspace=0.38)
    axes = fig.subplots(n, 2, squeeze=False)
    drawn = []
    for row, (surf, g) in enumerate(groups.items()):
        drawn += g
        for col, name in enumerate(("s_1", "s_2")):
            ax = axes[row, col]
            for r in g:
                _curve(ax, r, r.series["t"].to_numpy(), r.series[name].to_numpy(), look)
            ax.set_ylabel(F.label(name))
            F.fit(ax)
            F.few_ticks(ax, 4, 4)
            if col == 0:
                ax.set_title(surf, fontsize=6.5, pad=2, loc="left")
        axes[row, 0].set_xlabel("t (s)")
        axes[row, 1].set_xlabel("t (s)")
    _legend(fig, drawn, look)
    none = [r.controller for r in runs if not look.surface.get(r.controller)]
    cap = (f"Sliding variables ({shown}), one row per surface: only controllers with the same surface are "
           f"compared." + (f" No sliding surface: {', '.join(none)}." if none else "")
           + _fail_note(drawn) + _coincide_note(drawn, ["s_1", "s_2"]))
    return F.finish(fig, key, "Sliding variables", cap, png=True)


def scenario_figures(scenario: str, runs: list[Run], look: Look, slug: str, shown: str) -> list[F.Fig]:
    """The appendix figures of one scenario from its representative runs (one a controller).

    PNG (130 dpi) for both the HTML and the PDF: half the drawing of an SVG plus a PNG copy
    (WeasyPrint draws these many-line SVGs slowly), and about the same bytes.
    """
    figs = [fig_xy(runs, look, f"{slug}-xy", shown),
            fig_lines(runs, look, ["x_e", "y_e", "theta_e"], f"{slug}-err", "Tracking errors",
                      f"Tracking errors (6) against time ({shown}); θ_e wrapped to (−π, π]."),
            fig_lines(runs, look, ["v_e", "omega_e"], f"{slug}-vel", "Velocity tracking errors",
                      f"Velocity tracking errors μ_e = μ_c − μ (17) ({shown}).", height=1.5,
                      transforms={"v_e": lambda s: (s["v_c"] - s["v"]).to_numpy(),
                                  "omega_e": lambda s: (s["omega_c"] - s["omega"]).to_numpy()}),
            fig_torques(runs, look, f"{slug}-tau", shown),
            fig_sliding(runs, look, f"{slug}-s", shown)]
    adaptive = [r for r in runs if any(r.declares(f"xi_{i}") for i in range(3))]
    if adaptive:
        fixed = [r.controller for r in runs if r not in adaptive]
        figs.append(fig_lines(adaptive, look, ["xi_0", "xi_1", "xi_2"], f"{slug}-xi", "Adaptive estimates",
                              f"Adaptive estimates ξ̂ ({shown})."
                              + (f" No ξ̂ (its loop has none): {', '.join(fixed)}." if fixed else ""), height=1.2))
    estimating = [r for r in runs if r.declares("d_hat")]
    if estimating:
        none = [r.controller for r in runs if r not in estimating]
        figs.append(fig_lines(estimating, look, ["d_hat"], f"{slug}-dhat", "Disturbance estimates",
                              f"The disturbance estimate d̂ each loop computes ({shown}); for the adaptive laws the "
                              f"bound ξ̂_0 + ξ̂_1‖q‖ + ξ̂_2‖q'‖²."
                              + (f" No d̂ (its loop has none): {', '.join(none)}." if none else ""), height=1.4))
    figs.append(fig_signals(runs, look, f"{slug}-own", shown))
    if not _zero(runs, "d_1") or not _zero(runs, "d_2"):
        figs.append(fig_lines(runs, look, ["d_1", "d_2"], f"{slug}-d", "Disturbance",
                              f"External disturbance τ̄_d applied to the plant, incl. friction ({shown}).",
                              height=1.2))
    return [f for f in figs if f is not None]
