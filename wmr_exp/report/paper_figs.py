"""The paper's Figs. 3–8 (Ye & Wang 2020, section 5), regenerated from one run of the sweep.

Captions are the paper's, word for word; axes and units are the paper's quantities in SI.
The paper's simulation has the disturbance on (Fig. 6 shows the torques "under additional
disturbance torque", Fig. 7 the disturbance), so the ``paper`` controller's run with the
sinusoidal disturbance is used when the sweep has one.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .figures import HALF_WIDTH, Fig, envelope, finish, label, new_figure, thin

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
    ok = df[(df["controller_label"] == "paper") & df["status"].isin(["ok", "lost", "diverged"])]
    if ok.empty:
        return None
    if "disturbance" in ok:
        sin = ok[ok["disturbance"].astype(str).str.contains("sinusoidal")]
        if len(sin):
            ok = sin
    return ok.sort_values(["seed", "run_dir"], kind="stable").iloc[0]


def _lines(s: pd.DataFrame, cols, styles, labels, ax):
    for c, st, lab in zip(cols, styles, labels):
        t, y = thin(s["t"].to_numpy(), s[c].to_numpy())
        ax.plot(t, y, st, label=lab, lw=1.1)


def paper_figures(s: pd.DataFrame, where: str) -> list[Fig]:
    """Figs. 3–8 from one run's series; ``where`` names the run in the notes under the captions."""
    figs = []
    t = s["t"].to_numpy()

    fig = new_figure(HALF_WIDTH, 5.2, margins=M)
    ax = fig.add_subplot()
    _, xr, yr, x, y = thin(t, s["x_ref"].to_numpy(), s["y_ref"].to_numpy(), s["x"].to_numpy(), s["y"].to_numpy())
    ax.plot(xr, yr, "r--", lw=1.4, label="reference trajectory")
    ax.plot(x, y, "b-", lw=1.1, label="actual trajectory")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(**LEG)
    figs.append(finish(fig, "paper-fig3", "Fig. 3", f"Fig. 3. {CAPTIONS[3]}"))

    fig = new_figure(HALF_WIDTH, 3.0, margins=M)
    ax = fig.add_subplot()
    _lines(s, ["x_e", "y_e", "theta_e"], ["b-", "r--", "g-."], [label("x_e"), label("y_e"), label("theta_e")], ax)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("tracking error")
    ax.legend(**LEG)
    figs.append(finish(fig, "paper-fig4", "Fig. 4", f"Fig. 4. {CAPTIONS[4]}"))

    fig = new_figure(HALF_WIDTH, 4.4, margins=M)
    a1, a2 = fig.subplots(2, 1, sharex=True)
    _lines(s, ["v", "v_c"], ["b-", "r--"], ["$v$ (actual)", "$v_c$ (desired)"], a1)
    a1.set_ylabel("linear velocity (m/s)")
    a1.legend(**LEG)
    _lines(s, ["omega", "omega_c"], ["b-", "r--"], [r"$\omega$ (actual)", r"$\omega_c$ (desired)"], a2)
    a2.set_ylabel("angular velocity (rad/s)")
    a2.set_xlabel("Time (s)")
    a2.legend(**LEG)
    figs.append(finish(fig, "paper-fig5", "Fig. 5", f"Fig. 5. {CAPTIONS[5]}"))

    fig = new_figure(HALF_WIDTH, 3.2, margins=M)
    ax = fig.add_subplot()
    for c, color, lab in (("tau_1", "b", r"$\tau_1$"), ("tau_2", "r", r"$\tau_2$")):
        tb, lo, hi, mean = envelope(t, s[c].to_numpy())
        ax.fill_between(tb, lo, hi, color=color, alpha=0.25, lw=0)
        ax.plot(tb, mean, color=color, lw=0.9, label=lab)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("control torque (N·m)")
    ax.legend(**LEG)
    figs.append(finish(fig, "paper-fig6", "Fig. 6", f"Fig. 6. {CAPTIONS[6]}"))

    fig = new_figure(HALF_WIDTH, 3.0, margins=M)
    ax = fig.add_subplot()
    _lines(s, ["d_1", "d_2"], ["b-", "r--"], ["$d_1$: force (N)", "$d_2$: torque (N·m)"], ax)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("disturbance (N, N·m)")
    ax.legend(**LEG)
    figs.append(finish(fig, "paper-fig7", "Fig. 7", f"Fig. 7. {CAPTIONS[7]}"))

    fig = new_figure(HALF_WIDTH, 3.0, margins=M)
    ax = fig.add_subplot()
    _lines(s, ["xi_0", "xi_1", "xi_2"], ["b-", "r--", "g-."], [label("xi_0"), label("xi_1"), label("xi_2")], ax)
    ax.set_xlabel("Time (s)")
    ax.set_ylabel("adaptive gains")
    ax.legend(**LEG)
    figs.append(finish(fig, "paper-fig8", "Fig. 8", f"Fig. 8. {CAPTIONS[8]}", glyph_paths=True))
    for f in figs:
        f.title = f.caption
        f.note = where
    if not np.isfinite(s[["d_1", "d_2"]].to_numpy()).any():  # pragma: no cover - defensive
        figs[4].note += " (no disturbance recorded)"
    return figs
