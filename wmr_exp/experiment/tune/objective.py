"""The tuning objective of one run and of a trial (its mean over the training runs)."""

from __future__ import annotations

import math

from .protocol import Objective

OK = "ok"


def run_objective(rec: dict, obj: Objective) -> float:
    """J_run = sum_m w_m * metric_m for an ok run; ``obj.penalty`` for any other status
    (diverged, lost, failed) and for an ok run with a missing term (e.g. no torque)."""
    if rec.get("status") != OK:
        return obj.penalty
    total = 0.0
    for name, w in obj.terms.items():
        value = rec.get(name)
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            return obj.penalty
        total += w * float(value)
    return total


def trial_summary(records: list[dict], obj: Objective) -> dict:
    """The trial's objective (mean J_run over its runs), each term's mean over the ok runs
    (for the Pareto fronts), and the status counts."""
    js = [run_objective(r, obj) for r in records]
    out = {"objective": sum(js) / len(js) if js else obj.penalty}
    ok = [r for r in records if r.get("status") == OK]
    for name in obj.terms:
        vals = [float(r[name]) for r in ok if isinstance(r.get(name), (int, float)) and math.isfinite(r[name])]
        out[name] = sum(vals) / len(vals) if vals else math.nan
    statuses = [str(r.get("status")) for r in records]
    out["n_runs"] = len(records)
    out["n_ok"] = statuses.count(OK)
    out["status"] = OK if out["n_ok"] == len(records) else next(s for s in statuses if s != OK)
    return out
