"""Why a claim fails, named from the ablations in the data (issue 21, point 5; SPEC §6.3).

Each test compares the paper's law with a variant that differs in one part, on the same scenarios
and seeds, and says what the difference shows; only what the data hold is said:

* adaptation: ``no_adapt`` ((15)+(23), the same gains, ξ̂ frozen) keeps tracking where the law
  with (22) failed -> the adaptation (22) is the cause;
* dead zone: ``paper_deadzone`` ((31)-(33)) keeps tracking there -> the dead zone is a repair;
* sampled data: the paper preset at several control periods (:mod:`.verdict_runs`): the failure
  comes later at a finer dt, or not at all -> a sampled-data effect;
* outer loop: (15) with the ideal inner loop converges -> the failure is the inner loop's;
* horizon: the paper's own setup (20 s) holds and the sweep's failures all come later -> beyond
  the paper's horizon;
* size: the sweep's disturbances take a larger share of the control authority than the paper's.
"""

from __future__ import annotations


import numpy as np
import pandas as pd

from .evidence import FAILED, REPAIRS, Evidence

INNER_SAME = ("beta1", "beta2", "sigma1", "sigma2", "eps1", "eps2", "eta1", "eta2")


def _fmt(x, d=3):
    from .content import fmt

    return fmt(x, d)


def _same_gains(ev: Evidence, a: str, b: str) -> bool:
    ia = ((ev.configs.get(a) or {}).get("controller") or {}).get("inner") or {}
    ib = ((ev.configs.get(b) or {}).get("controller") or {}).get("inner") or {}
    oa = ((ev.configs.get(a) or {}).get("controller") or {}).get("outer") or {}
    ob = ((ev.configs.get(b) or {}).get("controller") or {}).get("outer") or {}
    return all(ia.get(k) == ib.get(k) for k in INNER_SAME) and oa == ob


def failed_runs(ev: Evidence, ctrls: list[str], scenarios=None) -> pd.DataFrame:
    rows = ev.rows(ctrls, scenarios)
    return rows[rows["status"].isin(FAILED)]


def held_where_failed(ev: Evidence, failed: pd.DataFrame, other: str) -> tuple[int, int]:
    """Of the (scenario, seed) blocks in ``failed``, in how many ``other`` ran and kept tracking."""
    df = ev.df[(ev.df["controller_label"] == other) & (ev.df["status"] != "failed")]
    keys = set(zip(failed["scenario"], failed["seed"]))
    mine = df[[k in keys for k in zip(df["scenario"], df["seed"])]]
    return int((mine["status"] == "ok").sum()), len(mine)


def adaptation(ev: Evidence, law_ctrls: list[str], scenarios=None) -> list[str]:
    failed = failed_runs(ev, law_ctrls, scenarios)
    if not len(failed):
        return []
    out = []
    for law, text in (("frozen", "ξ̂ frozen"), ("deadzone", "the dead zone (31)–(33)")):
        for other in ev.laws[law]:
            if other in law_ctrls:
                continue
            held, n = held_where_failed(ev, failed, other)
            if not n:
                continue
            gains = "same gains" if _same_gains(ev, law_ctrls[0], other) else "its own gains"
            if law == "frozen" and held == n:
                out.append(f"(22)'s ξ̂ drifts: {other} ({gains}, {text}) tracks {held} of the {n} runs where "
                           f"{law_ctrls[0]} fails")
            elif law == "frozen" and held:
                out.append(f"mostly (22)'s adaptation: {other} ({gains}, {text}) tracks {held} of those {n}")
            elif law == "deadzone":
                out.append(f"{other} ({text}) tracks {held} of those {n}")
    for other in ev.laws["repair"]:   # a repair of (22)/(23) that keeps tracking there names the part it changes
        held, n = held_where_failed(ev, failed, other)
        if n:
            kind = str((((ev.configs.get(other) or {}).get("controller") or {}).get("inner") or {}).get("kind"))
            out.append(f"{other} ({REPAIRS.get(kind, kind)}) tracks {held} of those {n}")
    return out


def sampled_data(ladder: Evidence | None, paper_setup: bool = True) -> list[str]:
    """The paper preset over dt: failure times against the control period (``ladder``: the extra runs on the
    paper's setup, or a sweep of its own over dt)."""
    if ladder is None or not ladder.laws["paper"]:
        return []
    where = "on the paper's setup " if paper_setup else ""
    rows = ladder.rows(ladder.laws["paper"])
    if not len(rows):
        return []
    rows = rows.assign(dt=rows["scenario"].map(ladder.dt)).sort_values("dt", ascending=False)
    failed = rows[rows["status"].isin(FAILED)]
    held = rows[rows["status"] == "ok"]
    if not len(failed):
        return []
    times = " / ".join(_fmt(t) for t in failed["t_fail"])
    dts = " / ".join(_fmt(1e3 * d) for d in failed["dt"])
    text = f"diverges at t = {times} s for dt = {dts} ms"
    later = np.all(np.diff(failed["t_fail"].to_numpy(float)) > 0) if len(failed) > 1 else False
    h = _fmt(max(ladder.horizon.values()))
    if len(held) and held["dt"].max() < failed["dt"].min():
        return [f"sampled-data: {where}it {text}, none at dt = "
                f"{' / '.join(_fmt(1e3 * d) for d in held['dt'])} ms ({h} s)"]
    if later:
        return [f"sampled-data: {where}it {text}, later the finer the control period ({h} s)"]
    return [f"{where}it {text} ({h} s): not a matter of the control period"]


def outer_loop(ladder: Evidence | None, sweep: Evidence) -> list[str]:
    evs = [e for e in (ladder, sweep) if e is not None and e.laws["ideal"]]
    if not evs:
        return []
    rows = evs[0].rows(evs[0].laws["ideal"])
    ok = rows[rows["status"] == "ok"]
    conv = pd.to_numeric(ok["conv_time"], errors="coerce")
    if len(rows) and len(ok) == len(rows) and np.isfinite(conv).all():
        return [f"(15) with the ideal inner loop converges by {_fmt(conv.max())} s in {len(rows)} of {len(rows)}: "
                f"not the outer loop"]
    return []


def horizon(c, ev: Evidence, failed: pd.DataFrame, paper_h: float = 20.0) -> list[str]:
    if c.setup is None or c.setup.verdict != "reproduced" or not len(failed):
        return []
    t = failed["t_fail"].to_numpy(float)
    t = t[np.isfinite(t)]
    if t.size and t.min() > paper_h:
        return [f"beyond the paper's {_fmt(paper_h)} s horizon: first failure at {_fmt(t.min())} s, median "
                f"{_fmt(float(np.median(t)))} s"]
    return []


def size(ev: Evidence, setup: Evidence | None, ctrls: list[str]) -> list[str]:
    if setup is None or "dist_frac" not in ev.df or "dist_frac" not in setup.df:
        return []
    mine = pd.to_numeric(ev.rows(ctrls)["dist_frac"], errors="coerce")
    theirs = pd.to_numeric(setup.rows(setup.laws["paper"] or ctrls)["dist_frac"], errors="coerce")
    theirs = theirs[theirs > 0]
    if not len(theirs) or not mine.notna().any():
        return []
    ratio = float(mine.max() / theirs.max())
    if ratio <= 1.5:
        return []
    return [f"disturbances up to {_fmt(ratio, 2)}× the paper's share of the control authority (dist_frac ≤ "
            f"{_fmt(mine.max(), 2)} against {_fmt(theirs.max(), 2)})"]


def explain(c, ev: Evidence, setup: Evidence | None, ladder: Evidence | None) -> list[str]:
    """The causes of a claim's failure, most telling first (none when it holds or nothing in the data
    names one)."""
    if c.verdict != "not reproduced":
        if c.key == "thm2" and c.verdict == "reproduced" and ev.laws["paper"]:
            failed = failed_runs(ev, ev.laws["paper"])
            if len(failed):   # the part holds; the full law fails for another reason
                return [f"the full law (15)+(23)+(22) fails in {len(failed)} of {len(ev.rows(ev.laws['paper']))} runs: "
                        f"not (15)'s doing (Theorem 1)"]
        return []
    law = "deadzone" if c.key == "remark2" else "paper"
    ctrls = ev.laws[law]
    if not ctrls:
        return []
    parts: list[str] = []
    failed = failed_runs(ev, ctrls)
    if law == "paper":
        parts += adaptation(ev, ctrls)
        # the control period: from the extra runs, or from the sweep itself when it varies dt (+sweep=timestep)
        parts += sampled_data(ladder) or (sampled_data(ev, paper_setup=False)
                                          if len({d for d in ev.dt.values() if d == d}) > 1 else [])
        if c.key in ("thm1", "robust"):
            parts += outer_loop(ladder, ev)
    else:
        for other in ev.laws["frozen"]:
            held, n = held_where_failed(ev, failed, other) if len(failed) else (0, 0)
            if n:
                parts.append(f"{other} (ξ̂ frozen) tracks {held} of {n} of the runs where {ctrls[0]} failed")
    parts += horizon(c, ev, failed)
    if c.key in ("robust", "remark2", "fig8"):
        parts += size(ev, setup, ctrls)
    return parts
