"""The headline tables: one per post-transient metric (SPEC §6.1), scenario × controller,
each cell the mean over seeds with its 95 % CI, or the single value of a scenario whose
seeds all give the same run (marked ``det.``), with the runs that diverged or were lost.
"""

from __future__ import annotations

import math

from .content import attr, fmt
from .load import finite

CI_DIGITS = 3


def headline_metrics() -> tuple[str, ...]:
    from ..core.metrics import HEADLINE

    return HEADLINE


def _cell(cell, counts: dict) -> dict:
    n_fail = counts.get("diverged", 0) + counts.get("lost", 0)
    fail = []
    if counts.get("diverged"):
        fail.append(f"div. {counts['diverged']}/{counts['runs']}")
    if counts.get("lost"):
        fail.append(f"lost {counts['lost']}/{counts['runs']}")
    single = bool(getattr(cell, "single", False))
    if cell.n == 0:
        main, ci = ("–" if n_fail < counts.get("runs", 0) or not n_fail else "none finished"), ""
    elif cell.n_inf:
        main = "never" if cell.n_inf == cell.n else "∞"
        ci = "" if cell.n_inf == cell.n else f"{cell.n_inf}/{cell.n} never"
    elif not finite(cell.mean):
        main, ci = "n/a", ""
    else:
        main = fmt(cell.mean, CI_DIGITS)
        if single:
            ci = "det."
        elif finite(cell.lo) and finite(cell.hi):
            ci = f"[{fmt(cell.lo, CI_DIGITS)}, {fmt(cell.hi, CI_DIGITS)}]"
        else:
            ci = f"n = {cell.n}"
    return {"main": main, "ci": ci, "fail": ", ".join(fail), "best": bool(cell.best), "mean": attr(cell.mean),
            "lo": attr(cell.lo), "hi": attr(cell.hi), "n": cell.n, "single": int(single)}


def headline_tables(scen_stats, controllers: list[str]) -> list[dict]:
    """One table per headline metric that has a value somewhere (onset metrics need an onset)."""
    from .content import METRIC_HELP, METRIC_TITLES
    from .figures import metric_units

    out = []
    for m in headline_metrics():
        rows, any_value = [], False
        for st in scen_stats:
            if m not in next(iter(st.table.values()), {}):
                continue
            cells = []
            for c in controllers:
                if c not in st.table:
                    cells.append({"main": "–", "ci": "", "fail": "", "best": False, "mean": "nan", "lo": "nan",
                                  "hi": "nan", "n": 0, "single": 0, "controller": c})
                    continue
                cell = _cell(st.table[c][m], st.counts[c])
                any_value |= cell["main"] not in ("–", "n/a", "none finished")
                cells.append({**cell, "controller": c})
            _best_of_complete(cells)
            rows.append({"scenario": st.name, "cells": cells,
                         "stochastic": bool(getattr(st, "stochastic", True))})
        if not rows or not any_value:
            continue
        out.append({"metric": m, "title": METRIC_TITLES.get(m, m), "unit": metric_units().get(m, ""),
                    "help": METRIC_HELP.get(m, ""), "rows": rows})
    return out


def _best_of_complete(cells: list[dict]) -> None:
    """Bold the lowest mean among the controllers none of whose runs diverged or was lost here (a mean
    over the few survivors of a controller that mostly failed is not a win)."""
    vals = {i: float(c["mean"]) for i, c in enumerate(cells)
            if not c["fail"] and c["mean"] not in ("nan", "inf", "-inf") and c["n"]}
    low = min(vals.values()) if vals else math.nan
    for i, c in enumerate(cells):
        c["best"] = i in vals and len(vals) > 1 and vals[i] - low <= 1e-12 * max(1.0, abs(low))


def what_to_see(table: dict) -> str:
    """A generated sentence for the caption: which controller is lowest in how many scenarios."""
    wins: dict[str, int] = {}
    n = 0
    for r in table["rows"]:
        best = [c["controller"] for c in r["cells"] if c["best"]]
        if best:
            n += 1
            for b in best:
                wins[b] = wins.get(b, 0) + 1
    if not wins:
        return ""
    top = sorted(wins.items(), key=lambda kv: -kv[1])   # every winner, not the first few
    return ("Lowest mean among the controllers that never failed there (bold): "
            + ", ".join(f"{c} in {k}" for c, k in top) + f" of {n} scenarios.")
