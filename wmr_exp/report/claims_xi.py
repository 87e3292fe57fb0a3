"""Fig. 8 and Remark 2: do the adaptive estimates ξ̂ reach a stable state?

Decided per run on the robust motion of :mod:`.robust_rates` when the run's series was read
(the second half of what is measured, stopping MARGIN before a failure, the steps after a
disturbance onset not counted), else on the sweep's ``xi_i_rate`` metrics (least-squares slope
over the second half, times T/2). An estimate is stable when it changed by at most XI_STABLE of
its final value; the claim holds when every run keeps tracking and every estimate is stable.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .claim import NOT_REPRODUCED, NOT_TESTED, REPRODUCED, Claim, horizon_text, missing, no_law, runs_text
from .evidence import Evidence, fail_text, failures

XI_STABLE = 0.01
XI_FLOOR = 1e-9
SUBSCRIPT = {"0": "₀", "1": "₁", "2": "₂"}


def fmt3(x, d=3):
    from .content import fmt

    return fmt(x, d)


def unit_of(col: str) -> str:
    from .figures import metric_units

    return metric_units().get(col, "")


def motion(ev: Evidence, rows: pd.DataFrame) -> tuple[pd.DataFrame, list[str], int]:
    """Per run of ``rows`` that is measured (ok runs; failed runs only from their series): the
    rate and the relative change of each estimate; the estimates used; how many came from series."""
    out, from_series = {}, 0
    for idx, r in rows.iterrows():
        m = ev.xi.get(r["run_dir"])
        if m is not None and math.isfinite(m.get("counted", math.nan)) and m["counted"] > 0:
            from_series += 1
            out[idx] = {**{f"rate{i}": m["rate"][i] for i in range(3)}, **{f"rel{i}": m["rel"][i] for i in range(3)},
                        "last": m.get("last_move", math.nan), "series": True}
        elif r["status"] == "ok":
            row = {"series": False, "last": math.nan}
            half = ev.horizon.get(r["scenario"], math.nan) / 2
            for i in range(3):
                rate = pd.to_numeric(pd.Series([r.get(f"xi_{i}_rate", math.nan)]), errors="coerce").iloc[0]
                final = abs(pd.to_numeric(pd.Series([r.get(f"xi_{i}_final", math.nan)]), errors="coerce").iloc[0])
                ch = abs(rate) * half
                rel = (0.0 if ch <= XI_FLOOR else math.inf) if not final > XI_FLOOR else ch / final
                row[f"rate{i}"], row[f"rel{i}"] = rate, (rel if rate == rate else math.nan)
            out[idx] = row
    g = pd.DataFrame.from_dict(out, orient="index")
    used = [i for i in "012" if f"rel{i}" in g and g[f"rel{i}"].notna().any()]
    return g, used, from_series


def xi_claim(ev: Evidence, c, law: str):

    ctrls = ev.laws[law]
    if not ctrls:
        c.number = no_law(ev, law)
        return c
    rows = ev.rows(ctrls)
    f = failures(rows)
    g, used, n_series = motion(ev, rows)
    ok_idx = [i for i in g.index if rows.at[i, "status"] == "ok"] if len(g) else []
    bad_idx = [i for i in g.index if rows.at[i, "status"] != "ok"] if len(g) else []
    if not used and not f["bad"]:
        c.number = missing("xi_0_rate, xi_1_rate, xi_2_rate")
        return c
    c.runs = runs_text(rows, ev)
    parts, stable = [], True
    ok = g.loc[ok_idx] if ok_idx else g.iloc[:0]
    if used and len(ok):
        rel = ok[[f"rel{i}" for i in used]].astype(float).fillna(np.inf)
        moving = {i: int((rel[f"rel{i}"] > XI_STABLE).sum()) for i in used}
        stable = int((rel.max(axis=1) > XI_STABLE).sum()) == 0
        if stable:
            parts.append(f"every ξ̂_i changed by ≤ {XI_STABLE:.0%} over the second half in all {len(ok)} finished "
                         f"run(s)")
        else:
            worst = max(used, key=lambda i: (moving[i], float(np.nanmedian(rel[f"rel{i}"].replace(np.inf, np.nan)))))
            sel = rel[f"rel{worst}"] > XI_STABLE
            r = ok.loc[sel, f"rate{worst}"].to_numpy(dtype=float)
            med = float(np.nanmedian(r))
            word = "still rising" if med > 0 else "still falling"
            parts.append(f"ξ̂{SUBSCRIPT[worst]} {word} at {fmt3(med)} {unit_of(f'xi_{worst}_rate')} at "
                         f"{horizon_text(ev, rows)} (median over the {moving[worst]} of {len(ok)} finished run(s) where it "
                         f"changed by > {XI_STABLE:.0%} over the second half; up to {fmt3(np.nanmax(np.abs(r)))})")
    if f["bad"]:
        parts.append(fail_text(f))
        bad = g.loc[bad_idx] if bad_idx else g.iloc[:0]
        if len(bad):
            best = None
            for i in used or list("012"):
                r = bad[f"rate{i}"].to_numpy(dtype=float) if f"rate{i}" in bad else np.array([])
                r = r[np.isfinite(r)]
                if r.size and (best is None or np.median(r) > best[1]):
                    best = (i, float(np.median(r)), r.size)
            if best and best[1] > 0:
                i, med, n = best
                parts.append(f"before failing, ξ̂{SUBSCRIPT[i]} rose at {fmt3(med)} {unit_of(f'xi_{i}_rate')} (median of "
                             f"{n} failed run(s), measured to 0.5 s before the failure)")
    if n_series:
        parts.append(f"{n_series} of {len(rows)} run(s) measured on their series, steps within "
                     f"{fmt3(ev.onset_window)} s after a disturbance onset not counted")
    c.number = "; ".join(parts)
    c.verdict = REPRODUCED if stable and not f["bad"] and used and len(ok) else NOT_REPRODUCED
    return c


def fig8(ev: Evidence):

    c = Claim("fig8", "Fig. 8", "the adaptive estimates ξ̂₀, ξ̂₁, ξ̂₂ reach a stable state in finite time",
              f"each ξ̂_i changes by ≤ {XI_STABLE:.0%} of its final value over the second half in every run, "
              f"none diverged or lost", NOT_TESTED, "")
    return xi_claim(ev, c, "paper")


def remark2(ev: Evidence):

    c = Claim("remark2", "Remark 2, (31)–(33)", "the dead-zone adaptation stops ξ̂ from rising all the time",
              "as for Fig. 8, for the dead-zone variant (ι in the controller table)", NOT_TESTED, "")
    return xi_claim(ev, c, "deadzone")
