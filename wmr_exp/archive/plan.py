"""Which archived runs are re-run, how (identity or the verifier's tolerances), at what cost, and
running them (in this process, or in a pool of processes that end with the verifier).

The cost is the verifier's budget: each run's ``sim.duration / sim.dt`` samples, read from its
archived config, must be at most ``Limits.max_run_samples`` and all of them together at most
``Limits.max_total`` (``--max-run-samples``, ``--max-total``), checked before anything is simulated.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context

from ..experiment.lifecycle import die_with_parent
from . import envinfo
from .guard import TOLERANCES, Limits, shown
from .index import RunView
from .rerun import rerun_one


def tolerances(rtol: float | None = None, atol: float | None = None) -> dict:
    """The verifier's tolerances (:data:`.guard.TOLERANCES`), with ``rtol``/``atol`` for every kind."""
    return {kind: {"rtol": t["rtol"] if rtol is None else rtol, "atol": t["atol"] if atol is None else atol}
            for kind, t in TOLERANCES.items()}


def run_mode(prov: dict, archived_env: dict, now_env: dict, code_differs: bool) -> list[str]:
    """What differs between the run's code and environment and now (empty: identity expected).
    The code is the verifier's finding (the archived source's hash against this checkout's);
    the environment is what the archive records (a claim that only loosens the comparison to
    the verifier's own tolerances)."""
    diffs = ["code hash"] if code_differs else []
    if prov.get("python", archived_env.get("python")) != now_env["python"]:
        diffs.append("python")
    packages = archived_env.get("packages") if isinstance(archived_env.get("packages"), dict) else {}
    for p in envinfo.NUMERIC_PACKAGES:
        then = prov.get(f"version_{p}", packages.get(p))
        if then != now_env["packages"].get(p):
            diffs.append(p)
    for k in ("implementation", "machine", "libc", "cpu", "cpu_features_sha256"):
        if archived_env.get(k) != now_env.get(k):
            diffs.append(k)
    return diffs


def samples(cfg: dict | None) -> float:
    """``sim.duration / sim.dt`` of a config (0 when they are not positive numbers: the re-run's
    validation refuses such a config before it simulates; inf when not finite)."""
    sim = cfg.get("sim") if isinstance(cfg, dict) else None
    if not isinstance(sim, dict):
        return 0.0
    d, dt = sim.get("duration"), sim.get("dt")
    if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in (d, dt)):
        return 0.0
    try:
        n = float(d) / float(dt)
    except (ZeroDivisionError, OverflowError):
        return math.inf
    return n if n > 0 or math.isnan(n) else 0.0


def over_budget(views: list[RunView], limits: Limits) -> str:
    """Why re-running ``views`` would cost more than the verifier's budget ("" when it would not)."""
    total = 0.0
    for v in views:
        n = samples(v.cfg)
        if not n <= limits.max_run_samples:
            sim = v.cfg["sim"]
            return (f"run {shown(v.path, 100)} would simulate {n:.3g} samples (sim.duration "
                    f"{shown(sim.get('duration'), 20)} s / sim.dt {shown(sim.get('dt'), 20)} s), more than the "
                    f"verifier's {limits.max_run_samples:.3g} a run (--max-run-samples)")
        total += n
    if total > limits.max_total:
        return (f"re-running {len(views)} runs would simulate {total:.3g} samples, more than the verifier's "
                f"{limits.max_total:.3g} in all (--max-total; or re-run a --sample)")
    return ""


def crashed(task: dict, exc: BaseException) -> dict:
    return {"path": task["run"]["path"], "status": "?", "config": "?", "metrics": "FAIL", "series": "FAIL",
            "max_diff": math.nan, "column": "",
            "problems": [f"re-run crashed: {type(exc).__name__}: {shown(exc, 120)}"],
            "error": "", "files": {}}


def brief(row: dict) -> str:
    return "ok" if not row["problems"] and not row.get("error") else "MISMATCH"


def run_all(tasks: list[dict], jobs: int | None, say) -> list[dict]:
    """:func:`.rerun.rerun_one` of every task, in order; a pool of ``jobs`` spawned processes
    (that die with this one) when there are many."""
    if not tasks:
        return []
    jobs = jobs or min(os.cpu_count() or 1, len(tasks))
    if jobs <= 1 or len(tasks) < 16:
        rows = []
        for k, t in enumerate(tasks, 1):
            rows.append(rerun_one(t))
            say(f"  [{k}/{len(tasks)}] {shown(t['run']['path'], 100)}: {brief(rows[-1])}")
        return rows
    rows: list[dict | None] = [None] * len(tasks)
    ex = ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn"), initializer=die_with_parent)
    try:
        futures = {ex.submit(rerun_one, t): i for i, t in enumerate(tasks)}
        for k, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            try:
                rows[i] = fut.result()
            except Exception as exc:  # noqa: BLE001 - a crashed worker is a failed check
                rows[i] = crashed(tasks[i], exc)
            say(f"  [{k}/{len(tasks)}] {shown(tasks[i]['run']['path'], 100)}: {brief(rows[i])}")
    except BaseException:  # interrupted: the workers go now, not when they finish
        for proc in list(getattr(ex, "_processes", {}).values()):
            proc.kill()
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown()
    return rows  # type: ignore[return-value]
