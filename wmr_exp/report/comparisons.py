"""The body's comparison tables as plain data for the template: the reference against every other
controller per scenario and metric (full horizon and while both run), every pair pooled over the
blocks, the rankings with the probability of improvement, and the Kaplan–Meier table."""

from __future__ import annotations

import math

from .analysis import Analysis
from .both_running import FULL_OF, WINDOW_UNITS
from .content import attr, fmt

WINDOW_OF = {v: k for k, v in FULL_OF.items()}


def _units() -> dict:
    from .figures import metric_units

    return metric_units()


def _paired_cell(t, unit: str) -> dict:
    if t is None:
        return {"text": "–", "sub": "", "sig": False, "p": "nan", "p_holm": "nan", "n": 0, "diff": "nan"}
    if not math.isfinite(t.p):
        text = t.note or ("n = " + str(t.n))
        return {"text": fmt(t.median_diff, 3) if t.median_diff == t.median_diff else "–", "sub": text[:60],
                "sig": False, "p": "nan", "p_holm": "nan", "n": t.n, "diff": attr(t.median_diff)}
    ci = f" [{fmt(t.lo, 3)}, {fmt(t.hi, 3)}]" if math.isfinite(t.lo) and math.isfinite(t.hi) else ""
    sub = f"p_H = {fmt(t.p_holm, 2)}, n = {t.n}" + (f" ({t.n_worst} with a failure)" if t.n_worst else "")
    return {"text": f"{fmt(t.median_diff, 3)}{ci}", "sub": sub, "sig": t.significant, "p": attr(t.p),
            "p_holm": attr(t.p_holm), "n": t.n, "diff": attr(t.median_diff), "unit": unit}


def reference_tables(a: Analysis, metrics) -> list[dict]:
    """Per metric: rows = scenarios with tests, columns = the other controllers; each cell the median
    paired difference (controller − reference) [exact-bootstrap BCa CI] and p_Holm, and under it the
    same while both run (where the metric has a windowed form)."""
    units = _units()
    others = [c for c in a.controllers if c != a.reference]
    out = []
    for m in metrics:
        w = WINDOW_OF.get(m)
        rows = []
        for st in a.scen_stats:
            if not st.tests:
                continue
            cells = []
            for c in others:
                full = st.tests.get(c, {}).get(m)
                both = a.both.get((st.name, c), {}).get(w) if w else None
                cells.append({"controller": c, "full": _paired_cell(full, units.get(m, "")),
                              "both": _paired_cell(both, WINDOW_UNITS.get(w, "")) if w else None})
            if any(cell["full"]["text"] != "–" for cell in cells):
                rows.append({"scenario": st.name, "cells": cells})
        if rows:
            out.append({"metric": m, "unit": units.get(m, ""), "window": w, "window_unit": WINDOW_UNITS.get(w, ""),
                        "others": others, "rows": rows})
    return out


def pair_matrices(a: Analysis, metrics) -> list[dict]:
    """Per metric, a controllers × controllers matrix: cell (X, Y) the median ratio X / Y over the blocks
    (full horizon) and, under it, while both run; bold where p_Holm < 0.05."""
    full = {(t.metric, t.a, t.b): t for t in a.pairs_full}
    both = {(t.metric, t.a, t.b): t for t in a.pairs_both}
    out = []
    for m in metrics:
        w = WINDOW_OF.get(m)
        rows = []
        for x in a.controllers:
            cells = []
            for y in a.controllers:
                if x == y:
                    cells.append(None)
                    continue
                cells.append({"full": _ratio(full, m, x, y), "both": _ratio(both, w, x, y) if w else None})
            rows.append({"controller": x, "cells": cells})
        out.append({"metric": m, "window": w, "rows": rows, "controllers": a.controllers})
    return out


def _ratio(tests: dict, m: str, x: str, y: str) -> dict:
    t = tests.get((m, x, y))
    flip = False
    if t is None:
        t, flip = tests.get((m, y, x)), True
    if t is None or not t.n:
        return {"text": "–", "sig": False, "title": ""}
    ratio = (1.0 / t.ratio if t.ratio else math.inf) if flip else t.ratio
    text = ("∞" if math.isinf(ratio) else "0" if ratio == 0 else f"{ratio:.2g}") + "×"
    return {"text": text, "sig": t.significant, "title": f"p_Holm = {fmt(t.p_holm, 2)}, n = {t.n}"}


def ranking_table(a: Analysis) -> dict:
    rows = []
    for m, rk in a.rankings.items():
        order = rk.order()
        rows.append({"metric": m, "chi2": fmt(rk.chi2, 4), "p": "< 1e-10" if rk.p < 1e-10 else fmt(rk.p, 2),
                     "n": rk.n_blocks, "cd": fmt(rk.cd, 3),
                     "ranks": [{"text": fmt(rk.avg_ranks.get(c, math.nan), 3), "best": bool(order) and c == order[0]}
                               for c in a.controllers]})
    return {"rows": rows, "controllers": a.controllers}


def poi_matrix(a: Analysis, metric: str) -> dict:
    rows = []
    for x in a.controllers:
        cells = []
        for y in a.controllers:
            imp = a.improvement(metric, x, y) if x != y else None
            cells.append(None if imp is None or not math.isfinite(imp.p) else
                         {"text": f"{imp.p:.2f}", "ci": f"[{imp.lo:.2f}, {imp.hi:.2f}]",
                          "sure": imp.lo > 0.5 or imp.hi < 0.5})
        rows.append({"controller": x, "cells": cells})
    return {"metric": metric, "rows": rows, "controllers": a.controllers}


def km_table(a: Analysis, scenarios: list[str]) -> dict:
    """Rows = controllers, columns = scenarios: 'k/n fail, median [CI]'; the log-rank against the
    reference per scenario under it."""
    lr = {(t.scenario, t.controller): t for t in a.survival.tests}
    rows = []
    for c in a.controllers:
        cells = []
        for s in scenarios:
            cv = a.survival.curves.get((s, c))
            if cv is None:
                cells.append({"text": "–", "sub": "", "sig": False})
                continue
            text = f"{cv.events}/{cv.n}"
            if cv.events and math.isfinite(cv.median):
                hi = fmt(cv.median_hi, 3) if math.isfinite(cv.median_hi) else "∞"
                text += f", {fmt(cv.median, 3)} s [{fmt(cv.median_lo, 3)}, {hi}]"
            t = lr.get((s, c))
            sub = ""
            if t is not None and math.isfinite(t.p):
                sub = f"log-rank p_H = {fmt(t.p_holm, 2)}" + (" (fails less)" if t.significant and t.z < 0 else
                                                             " (fails more)" if t.significant else "")
            cells.append({"text": text, "sub": sub, "sig": t is not None and t.significant})
        rows.append({"controller": c, "cells": cells})
    return {"rows": rows, "scenarios": scenarios}
