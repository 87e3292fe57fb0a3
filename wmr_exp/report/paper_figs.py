"""The paper's Figs. 3–8 (Ye & Wang 2020, section 5), regenerated from one run of the sweep.

The paper's captions are kept word for word (``CAPTIONS``); the report adds, next to each,
what this run shows and whether it agrees with the paper (the verdicts of :mod:`.claims`).
Axes and units are the paper's quantities in SI. The paper's simulation has the disturbance
on (Fig. 6 shows the torques "under additional disturbance torque", Fig. 7 the disturbance),
so the ``paper`` controller's run with the sinusoidal disturbance is used when the sweep has
one. A run that diverged is drawn up to its divergence with a cross, on axes set by the
samples before the blow-up (:func:`figures.fit`).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import figures as F
from ..core.status import FINISHED

M = (0.75, 0.15, 0.15, 0.45)  # fixed margins (inches): left, right, top, bottom
LEG = {"loc": "best", "frameon": True, "framealpha": 0.9, "edgecolor": "0.8"}

CAPTIONS = {
    3: "Circular track tracking.",
    4: "Circular trajectory tracking error.",
    5: "Linear and angular velocity.",
    6: "Adaptive control torque.",
    7: "Disturbance.",
    8: "Adaptive gains.",
}


def pick_run(df: pd.DataFrame) -> pd.Series | None:
    """The run the figures come from: controller paper, disturbance sinusoidal if there is one."""
    ok = df[(df["controller_label"] == "paper") & df["status"].isin(FINISHED)]
    if ok.empty:
        return None
    if "disturbance" in ok:
        sin = ok[ok["disturbance"].astype(str).str.contains("sinusoidal")]
        if len(sin):
            ok = sin
    return ok.sort_values(["seed", "run_dir"], kind="stable").iloc[0]


def _lines(s: pd.DataFrame, cols, styles, labels, ax, failed: bool):
    t = s["t"].to_numpy()
    for c, st, lab in zip(cols, styles, labels):
        tt, y = F.thin(t, s[c].to_numpy())
        color, ls = st[0], st[1:]
        if failed:
            F.draw_failed(ax, tt, y, color, lab, ls=ls, lw=1.1, label=lab)
        else:
            ax.plot(tt, y, color=color, ls=ls, label=lab, lw=1.1)
            F.show(ax, tt, y)


def paper_figures(s: pd.DataFrame, where: str, status: str = "ok", notes: dict[int, str] | None = None) -> list[F.Fig]:
    """Figs. 3–8 from one run's series; ``where`` names the run, ``notes`` (figure number ->
    text) say what it shows against the paper."""
    notes = notes or {}
    failed = status in ("diverged", "lost")
    figs = []
    t = s["t"].to_numpy()

    fig = F.new_figure(F.HALF_WIDTH, 5.2, margins=M)
    ax = fig.add_subplot()
    _, xr, yr, x, y = F.thin(t, s["x_ref"].to_numpy(), s["y_ref"].to_numpy(), s["x"].to_numpy(), s["y"].to_numpy())
    ax.plot(xr, yr, "r", ls="--", lw=1.4, label="reference trajectory")
    F.show(ax, xr, yr)
    if failed:
        F.draw_failed(ax, x, y, "b", "actual trajectory", ls="-", lw=1.1, label="actual trajectory")
    else:
        ax.plot(x, y, "b-", lw=1.1, label="actual trajectory")
        F.show(ax, x, y)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    F.fit(ax, equal=True)
    ax.legend(**LEG)
    figs.append(F.finish(fig, "paper-fig3", "Fig. 3", f"Fig. 3. {CAPTIONS[3]}"))

    fig = F.new_figure(F.HALF_WIDTH, 3.0, margins=M)
    ax = fig.add_subplot()
    _lines(s, ["x_e", "y_e", "theta_e"], ["b-", "r--", "g-."], [F.label("x_e"), F.label("y_e"), F.label("theta_e")],
           ax, failed)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("tracking error")
    F.fit(ax)
    ax.legend(**LEG)
    figs.append(F.finish(fig, "paper-fig4", "Fig. 4", f"Fig. 4. {CAPTIONS[4]}"))

    fig = F.new_figure(F.HALF_WIDTH, 4.4, margins=M)
    a1, a2 = fig.subplots(2, 1, sharex=True)
    _lines(s, ["v", "v_c"], ["b-", "r--"], ["$v$ (actual)", "$v_c$ (desired)"], a1, failed)
    a1.set_ylabel("linear velocity (m/s)")
    _lines(s, ["omega", "omega_c"], ["b-", "r--"], [r"$\omega$ (actual)", r"$\omega_c$ (desired)"], a2, failed)
    a2.set_ylabel("angular velocity (rad/s)")
    a2.set_xlabel("Time (s)")
    F.fit(a1)
    F.fit(a2)
    a1.legend(**LEG)
    a2.legend(**LEG)
    figs.append(F.finish(fig, "paper-fig5", "Fig. 5", f"Fig. 5. {CAPTIONS[5]}"))

    fig = F.new_figure(F.HALF_WIDTH, 3.2, margins=M)
    ax = fig.add_subplot()
    for c, color, lab in (("tau_1", "b", r"$\tau_1$"), ("tau_2", "r", r"$\tau_2$")):
        tb, lo, hi, mean = F.envelope(t, s[c].to_numpy())
        if failed:
            F.draw_failed(ax, tb, mean, color, lab, lw=0.9, label=lab)
            ax.fill_between(tb, lo, hi, color=color, alpha=0.25, lw=0)
        else:
            ax.fill_between(tb, lo, hi, color=color, alpha=0.25, lw=0)
            ax.plot(tb, mean, color=color, lw=0.9, label=lab)
            F.show(ax, tb, lo)
            F.show(ax, tb, hi)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("control torque (N·m)")
    F.fit(ax)
    ax.legend(**LEG)
    figs.append(F.finish(fig, "paper-fig6", "Fig. 6", f"Fig. 6. {CAPTIONS[6]}"))

    quiet = not np.nanmax(np.abs(s[["d_1", "d_2"]].to_numpy()), initial=0.0) > 0
    if not quiet:
        fig = F.new_figure(F.HALF_WIDTH, 3.0, margins=M)
        ax = fig.add_subplot()
        _lines(s, ["d_1", "d_2"], ["b-", "r--"], ["$d_1$: force (N)", "$d_2$: torque (N·m)"], ax, False)
        ax.set_xlabel("Time (s)")
        ax.set_ylabel("disturbance (N, N·m)")
        F.fit(ax)
        ax.legend(**LEG)
        figs.append(F.finish(fig, "paper-fig7", "Fig. 7", f"Fig. 7. {CAPTIONS[7]}"))

    fig = F.new_figure(F.HALF_WIDTH, 3.0, margins=M)
    ax = fig.add_subplot()
    _lines(s, ["xi_0", "xi_1", "xi_2"], ["b-", "r--", "g-."], [F.label("xi_0"), F.label("xi_1"), F.label("xi_2")],
           ax, failed)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("adaptive gains")
    F.fit(ax)
    ax.legend(**LEG)
    figs.append(F.finish(fig, "paper-fig8", "Fig. 8", f"Fig. 8. {CAPTIONS[8]}", glyph_paths=True))
    for f in figs:
        f.title = f.caption
        no = int(f.key.rsplit("fig", 1)[1])
        f.note = " ".join(x for x in (notes.get(no, ""), where) if x)
    if quiet:
        figs.append(None)  # the caller says why Fig. 7 is not drawn
    return [f for f in figs if f is not None]


def figure_notes(row: pd.Series, facts: dict, claims: dict, horizon: float) -> dict[int, str]:
    """What each regenerated figure shows against the paper: this run's numbers, then the verdict
    over the whole sweep (``claims``: key -> claims.Claim)."""
    from .content import fmt

    status, t_fail = str(row.get("status", "ok")), float(row.get("t_fail", math.inf))
    stop = (f"This run diverged at t = {fmt(t_fail)} s (×)" if status == "diverged"
            else f"This run was lost from t = {fmt(t_fail)} s" if status == "lost" else "")

    def verdict(key, label):
        c = claims.get(key)
        return f" Verdict over the sweep ({label}): {c.verdict}." if c is not None else ""

    out = {}
    conv, sse = row.get("conv_time", math.nan), row.get("ss_err_pos", math.nan)
    run = stop or (f"This run: e_pos and |θ_e| within tolerance from t = {fmt(conv)} s on, s.s. error {fmt(sse)} m"
                   if math.isfinite(float(conv)) else f"This run never converged (s.s. error {fmt(sse)} m)")
    out[3] = out[4] = run + "." + verdict("thm2", "Theorem 2, Figs. 3–4")
    if "v_err_post" in facts:
        out[5] = ((stop + "; " if stop else "This run: ") + f"max |v_c − v| = {fmt(facts['v_err_post'], 3)} m/s, "
                  f"max |ω_c − ω| = {fmt(facts['omega_err_post'], 3)} rad/s after the transient." + verdict("fig5", "Fig. 5"))
    if "tau_env_first" in facts:
        out[6] = ((stop + "; " if stop else "This run: ") + f"chattering envelope ±{fmt(facts['tau_env_first'], 2)} N·m "
                  f"after the transient, ±{fmt(facts['tau_env_last'], 2)} N·m at t = {fmt(facts['t_end'])} s."
                  + verdict("fig6", "Fig. 6"))
    rates = [(i, row.get(f"xi_{i}_rate", math.nan)) for i in range(3)]
    rates = [(i, float(r)) for i, r in rates if r == r]
    if rates:
        out[8] = ("This run: over its second half ξ̂ still change at " + ", ".join(
            f"ξ̂{'₀₁₂'[i]} {fmt(r, 3)}" for i, r in rates) + f" per s (at T = {fmt(horizon)} s)." + verdict("fig8", "Fig. 8"))
    elif stop:
        out[8] = stop + ": ξ̂ grew until then." + verdict("fig8", "Fig. 8")
    return out
