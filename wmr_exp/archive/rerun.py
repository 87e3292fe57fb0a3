"""Re-running one archived run from its config, and comparing it with what the archive holds."""

from __future__ import annotations

import copy
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..experiment.identity import run_id
from ..names import CONFIG, METRICS, TIMESERIES

NOT_COMPARED = {"wall_time", "run_id"}  # a re-run takes its own time; run_id carries the code hash


def same_number(a, b, exact: bool, rtol: float, atol: float) -> bool:
    """Equal, or close within (rtol, atol) unless ``exact``; NaN equals NaN, inf equals inf of its sign."""
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
        return a == b
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b) or exact:
        return a == b
    return abs(a - b) <= atol + rtol * abs(a)


def compare_metrics(archived: dict, rerun: dict, exact: bool, tol: dict) -> list[tuple[str, object, object]]:
    """(key, archived, re-run) for every metric or status field that differs."""
    out = []
    for k in sorted((set(archived) | set(rerun)) - NOT_COMPARED):
        a, b = archived.get(k, "<absent>"), rerun.get(k, "<absent>")
        if not same_number(a, b, exact, tol["rtol"], tol["atol"]):
            out.append((k, a, b))
    return out


def compare_series(archived: dict, rerun: dict, exact: bool, tolerances: dict) -> dict:
    """Per column: the re-run is cast to the archived column's dtype (as the writer does), then
    compared with ``np.array_equal`` (exact) or ``np.isclose`` with the dtype's tolerances."""
    missing = sorted(set(archived) - set(rerun))
    extra = sorted(set(rerun) - set(archived))
    bad, within, worst, worst_col = [], False, 0.0, ""
    if missing or extra:
        bad.append(f"columns differ (not re-run: {', '.join(missing) or '-'}; new: {', '.join(extra) or '-'})")
    for col in sorted(set(archived) & set(rerun)):
        a = np.asarray(archived[col])
        b = np.ascontiguousarray(rerun[col], dtype=a.dtype)
        if a.shape != b.shape:
            bad.append(f"{col}: {a.shape[0]} samples archived, {b.shape[0]} re-run")
            worst, worst_col = math.inf, col
            continue
        a64, b64 = a.astype(np.float64), b.astype(np.float64)
        nan_a, nan_b = np.isnan(a64), np.isnan(b64)
        both = ~nan_a & ~nan_b
        with np.errstate(invalid="ignore"):
            d = np.abs(a64[both] - b64[both])
        d = np.where(np.isnan(d), np.inf, d)  # inf - inf of one sign is nan: only equal if equal
        d = np.where(a64[both] == b64[both], 0.0, d)
        diff = float(d.max()) if d.size else 0.0
        if np.any(nan_a != nan_b):
            diff = math.inf
        if diff > worst or (diff == worst and not worst_col):
            worst, worst_col = diff, col
        if np.array_equal(a, b, equal_nan=True):
            continue
        t = tolerances["series_float32" if a.dtype == np.float32 else "series_float64"]
        close = bool(np.all(np.isclose(b64, a64, rtol=t["rtol"], atol=t["atol"], equal_nan=True)))
        if exact or not close:
            bad.append(f"{col}: max |diff| {diff:.3g}" + (" (within tolerance, but identity was expected)"
                                                           if close and exact else ""))
        else:
            within = True
    return {"ok": not bad, "within": within and not bad, "max_diff": worst, "column": worst_col, "problems": bad}


def read_series(path: Path) -> dict:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    return {name: table.column(name).to_numpy() for name in table.column_names}


def resolved(cfg: dict) -> dict:
    """A config with any ${...} interpolation resolved (Hydra's own .hydra/config.yaml keeps them)."""
    from omegaconf import OmegaConf

    from ..experiment import runner  # noqa: F401 - registers the wmr_conf resolver

    return OmegaConf.to_container(OmegaConf.create(cfg), resolve=True) if isinstance(cfg, dict) else cfg


def rerun_one(task: dict) -> dict:
    """Re-run one archived run from its config.yaml (in a worker process) and compare."""
    import yaml

    from ..experiment.runner import execute, failed_record, metrics_record
    from ..experiment.io.run_files import write_json, write_timeseries
    from .pack import LOOPS_DIR

    root, run = Path(task["root"]), task["run"]
    run_dir = root / run["path"]
    loops_dir = root / LOOPS_DIR  # the archived sources of loops from outside wmr_exp
    if loops_dir.is_dir() and str(loops_dir) not in sys.path:
        sys.path.insert(0, str(loops_dir))
    row = {"path": run["path"], "error": "", "config": "ok", "config_note": ""}
    t0 = time.perf_counter()
    try:
        cfg_path = run_dir / CONFIG
        if not cfg_path.exists() and (run_dir / ".hydra" / "config.yaml").exists():
            cfg_path = run_dir / ".hydra" / "config.yaml"  # runs made before config.yaml was written
        cfg = yaml.safe_load(cfg_path.read_text())
        if cfg_path.parent.name == ".hydra":
            cfg = resolved(cfg)
        archived = json.loads((run_dir / METRICS).read_text())
    except Exception as exc:  # noqa: BLE001 - no readable config or metrics: the run cannot be checked
        return {**row, "error": f"cannot re-run: {type(exc).__name__}: {exc}", "status": "?", "metrics": "FAIL",
                "series": "FAIL", "max_diff": math.nan, "column": "", "problems": [], "seconds": 0.0}
    prov_hash = task.get("run_code_hash") or ""
    if prov_hash and archived.get("run_id") and run_id(cfg, prov_hash) != archived["run_id"]:
        row["config"] = "FAIL"
        row["config_note"] = "config.yaml is not the config this run was made from (its run_id does not match)"
    quiet_cfg = copy.deepcopy(cfg)
    quiet_cfg.setdefault("output", {})["mcap"] = False  # the re-run's files are for comparison only
    out_dir = Path(task["out"]) / run["path"]
    out_dir.mkdir(parents=True, exist_ok=True)
    series = None
    try:
        run_cfg, sim = execute(quiet_cfg)
        rec = metrics_record(run_cfg, sim, 0.0)
        series = sim.series
        write_timeseries(out_dir / TIMESERIES, sim.series, run_cfg.output.series_dtype)
    except Exception as exc:  # noqa: BLE001 - a run that failed when archived should fail again
        rec = failed_record(cfg, f"{type(exc).__name__}: {exc}", 0.0)
    (out_dir / CONFIG).write_text(yaml.safe_dump(cfg, sort_keys=False))
    write_json(out_dir / METRICS, rec)
    exact, tol = task["exact"], task["tolerances"]
    problems = []
    status_ok = archived.get("status") == rec.get("status")
    row["status"] = str(archived.get("status")) if status_ok else f"{archived.get('status')}->{rec.get('status')}"
    if not status_ok:
        problems.append(f"status {archived.get('status')} archived, {rec.get('status')} re-run"
                        + (f" ({rec.get('error')})" if rec.get("error") else ""))
    mdiff = compare_metrics(archived, rec, exact, tol["metrics"])
    if mdiff:
        row["metrics"] = f"FAIL ({len(mdiff)})"
        problems += [f"metric {k}: {a!r} archived, {b!r} re-run" for k, a, b in mdiff[:8]]
        if len(mdiff) > 8:
            problems.append(f"... and {len(mdiff) - 8} more metrics")
    else:
        exact_m = not compare_metrics(archived, rec, True, tol["metrics"])
        row["metrics"] = "same" if exact_m else "within tol"
    ts = run_dir / TIMESERIES
    if not ts.exists() and f"{run['path']}/{TIMESERIES}" in task.get("bad", ()):
        row.update(series="FAIL", max_diff=math.nan, column="")
        problems.append(f"series not compared: the archived {TIMESERIES} is damaged")
    elif not ts.exists():
        row.update(series="not archived", max_diff=math.nan, column="")
    elif series is None:
        row.update(series="FAIL", max_diff=math.nan, column="")
        problems.append("no series re-run (the run failed)")
    else:
        try:
            s = compare_series(read_series(ts), series, exact, tol)
        except Exception as exc:  # noqa: BLE001 - an unreadable parquet is a mismatch, not a crash
            s = {"ok": False, "within": False, "max_diff": math.nan, "column": "",
                 "problems": [f"cannot read {TIMESERIES}: {type(exc).__name__}: {exc}"]}
        row.update(series="same" if s["ok"] and not s["within"] else "within tol" if s["ok"] else "FAIL",
                   max_diff=s["max_diff"], column=s["column"])
        problems += [f"series {p}" for p in s["problems"][:8]]
        if len(s["problems"]) > 8:
            problems.append(f"... and {len(s['problems']) - 8} more columns")
    if row["config_note"]:
        problems.insert(0, row["config_note"])
    row.update(problems=problems, seconds=time.perf_counter() - t0)
    return row
