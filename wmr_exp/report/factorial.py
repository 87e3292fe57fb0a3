"""The report's factorial section (``+sweep=factorial``): outer and inner main effects.

With every outer loop crossed with every inner loop, the main effect of a loop on a metric is
the mean of the metric over its cells minus the grand mean (a balanced design: the same
scenarios and seeds in every cell). Cells are first averaged over seeds per scenario, so
the copies of a deterministic scenario count once. The ``ideal`` inner loop (mu = mu_c) has
no torque: it is the lower bound of tracking and has no effort or chattering, so torque
metrics are computed over the torque loops only.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from . import figures as F

OUTER, INNER = "controller/outer", "controller/inner"
IDEAL = "ideal"
METRICS = ("iae_pos_post", "peak_err_post", "control_effort", "chatter_rms")
TORQUE_METRICS = ("control_effort", "chatter_rms")


def cell_means(df: pd.DataFrame, metric: str) -> pd.DataFrame:
    """(outer, inner) x scenario means over seeds of the ok runs; NaN where none finished."""
    ok = df[df["status"] == "ok"]
    return ok.groupby([OUTER, INNER, "scenario"])[metric].mean().groupby(level=[0, 1]).mean().unstack()


def main_effects(df: pd.DataFrame, metric: str) -> dict:
    cells = cell_means(df, metric)
    if metric in TORQUE_METRICS and IDEAL in cells.columns:
        cells = cells.drop(columns=IDEAL)
    cells = cells.dropna(how="all", axis=1).dropna(how="all", axis=0)
    grand = float(np.nanmean(cells.to_numpy())) if cells.size else math.nan
    return {"metric": metric, "grand": grand, "cells": cells,
            "outer": {o: float(np.nanmean(cells.loc[o])) - grand for o in cells.index},
            "inner": {i: float(np.nanmean(cells[i])) - grand for i in cells.columns}}


def effects_figure(effects: list[dict]) -> F.Fig:
    fig = F.new_figure(F.WIDE_WIDTH, 2.4)
    axes = fig.subplots(1, len(effects))
    units = F.metric_units()
    for ax, e in zip(np.atleast_1d(axes), effects):
        labels = [f"outer {k}" for k in e["outer"]] + [f"inner {k}" for k in e["inner"]]
        vals = [*e["outer"].values(), *e["inner"].values()]
        colors = ["tab:blue"] * len(e["outer"]) + ["tab:orange"] * len(e["inner"])
        ax.barh(range(len(vals)), vals, color=colors)
        ax.set_yticks(range(len(vals)), labels, fontsize=6.5)
        ax.axvline(0, color="k", lw=0.6)
        ax.invert_yaxis()
        ax.set_title(f"{e['metric']} ({units.get(e['metric'], '')})", fontsize=8)
    return F.finish(fig, "main-effects", "Outer and inner main effects",
                    "Mean of each metric over a loop's cells minus the grand mean (blue: outer loops, orange: "
                    "inner loops); negative is better. Torque metrics leave out the ideal inner loop (no torque).")


def factorial_section(df: pd.DataFrame) -> dict | None:
    """The section's context for a sweep over both controller/outer and controller/inner."""
    if OUTER not in df or INNER not in df or df[OUTER].nunique() < 2 or df[INNER].nunique() < 2:
        return None
    metrics = [m for m in METRICS if m in df and df[m].notna().any()]
    effects = [main_effects(df, m) for m in metrics]
    tables = []
    for e in effects:
        cells = e["cells"]
        tables.append({"metric": e["metric"], "unit": F.metric_units().get(e["metric"], ""),
                       "inners": list(cells.columns), "grand": e["grand"],
                       "rows": [{"outer": o, "cells": [cells.loc[o, i] for i in cells.columns],
                                 "effect": e["outer"][o]} for o in cells.index],
                       "inner_effects": [e["inner"][i] for i in cells.columns]})
    with F.style():
        fig = effects_figure(effects)
    n_scen = df["scenario"].nunique() if "scenario" in df else 1
    return {"tables": tables, "figs": [fig], "n_scenarios": n_scen,
            "outers": sorted(df[OUTER].dropna().unique()), "inners": sorted(df[INNER].dropna().unique())}
