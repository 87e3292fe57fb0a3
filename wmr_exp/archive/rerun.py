"""Re-running one archived run from its config, and comparing it with what the archive holds."""

from __future__ import annotations

import copy
import math
import sys
import time
from pathlib import Path

import numpy as np

from ..experiment.identity import run_code_hash, run_id
from ..experiment.io.run_files import LOOPS_KEY, parse_loop_outputs
from ..names import CONFIG, HYDRA_DIR, INPUT_KEYS, MCAP, METRICS, TIMESERIES
from ..untrusted import read_parquet_kv
from .guard import Limits, TooLarge, Unsafe, inside, read_inside, shown

NOT_COMPARED = {"wall_time", "run_id"}  # a re-run takes its own time; run_id carries the code hash
WMR_CONF = "${wmr_conf:}"  # the one interpolation a re-run resolves: the archived code/src/conf/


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


def read_series(root: Path, name: str, rows: int, limits: Limits) -> dict:
    """The archived series ``name``, bounded (:meth:`.guard.Limits.parquet`): at most ``rows``
    samples (the re-run's length, which it must have), its bytes decoded within the verifier's cap."""
    try:
        table = limits.parquet(root, name, max_rows=rows)
    except TooLarge as exc:
        if exc.key == "rows":
            raise Unsafe(f"{exc.value} samples archived, {rows} re-run (not read)") from None
        raise
    if table.num_rows != rows:
        raise Unsafe(f"{table.num_rows} samples archived, {rows} re-run")
    return {c: table.column(c).to_numpy() for c in table.column_names}


class NotReRun(Exception):
    """The archived config asks for something a re-run does not do; ``str()`` says what."""


def _walk_strings(node, path=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _walk_strings(v, f"{path}.{k}" if path else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _walk_strings(v, f"{path}[{i}]")
    elif isinstance(node, str):
        yield path, node


def _get(cfg: dict, key: str):
    node = cfg
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _set(cfg: dict, key: str, value) -> None:
    *parents, leaf = key.split(".")
    node = cfg
    for part in parents:
        node = node[part]
    node[leaf] = value


def archived_config(root: Path, run: dict, conf_dir: str, limits: Limits,
                    trust: bool = False) -> tuple[dict, dict, str]:
    """(the config as archived, the config a re-run runs, the file it came from).

    Read only from inside the archive: ``config.yaml`` (else Hydra's ``.hydra/config.yaml``),
    bounded (bytes, depth, aliases, no tags); no interpolation is resolved except ``${wmr_conf:}``,
    which names the archived ``code/src/conf/``; every input file (:data:`wmr_exp.names.INPUT_KEYS`)
    must be one the archive carries; the verifier's limits replace any ``limits`` node (a run may
    simulate at most ``limits.max_run_samples``); a loop from outside wmr_exp
    (``controller.*.module``: code from the archive, or any module it names) only with ``trust``
    (``--run-archived-code``). NotReRun otherwise."""
    from ..experiment.config import RUN_BYTES_PER_SAMPLE

    run_dir = inside(root, run["path"], "dir")
    rel = CONFIG
    try:
        inside(run_dir, CONFIG, "file")
    except Unsafe:
        rel = f"{HYDRA_DIR}/config.yaml"  # runs made before config.yaml was written
    cfg = limits.yaml(root, f"{run['path']}/{rel}")
    if not isinstance(cfg, dict):
        raise NotReRun(f"{rel} is not a mapping")
    try:
        conf = inside(root, conf_dir, "dir")
    except Unsafe:
        conf = None
    run_cfg = copy.deepcopy(cfg)
    for key, value in _walk_strings(cfg):
        if "${" not in value:
            continue
        rest = value.replace(WMR_CONF, "")
        if "${" in rest or conf is None:
            raise NotReRun(f"{rel}: {shown(key, 40)} holds an interpolation ({shown(repr(value), 40)}), which a "
                           f"re-run does not resolve")
        _set_path(run_cfg, key, value.replace(WMR_CONF, str(conf)))
    run_cfg["limits"] = {"run_memory_gb": limits.max_run_samples * RUN_BYTES_PER_SAMPLE / 1e9}  # the verifier's
    ctrl = run_cfg.get("controller") if isinstance(run_cfg.get("controller"), dict) else {}
    for part in ("outer", "inner"):
        node = ctrl.get(part)
        if isinstance(node, dict) and node.get("module") is not None and not trust \
                and not _installed_loop(part, node.get("kind"), node["module"]):
            raise NotReRun(f"controller.{part}.module = {shown(repr(node['module']), 60)} is not a loop installed here: "
                           "--verify runs no code an archive brings or names (--run-archived-code does, for an "
                           "archive you trust)")
    for key in INPUT_KEYS:
        value = _get(run_cfg, key)
        if value is None:
            continue
        mapped = run.get("inputs", {}).get(key)
        if mapped is not None:
            _set(run_cfg, key, str(inside(root, mapped, "file")))
            continue
        where, rel_in = Path(str(value)), None
        if where.is_absolute():  # e.g. ${wmr_conf:}/waypoints/loop.csv, now in the archived code/src/conf/
            try:
                rel_in = where.relative_to(root).as_posix()
            except ValueError:
                pass
        if rel_in is None:
            raise NotReRun(f"{shown(key, 40)} = {shown(repr(value), 60)} names a file that is not in the archive; a "
                           "re-run reads only files inside it")
        _set(run_cfg, key, str(inside(root, rel_in, "file")))
    return cfg, run_cfg, rel


def _installed_loop(part: str, kind, module) -> bool:
    """Whether ``kind`` is a loop of the verifier's own installation (built in, or an installed
    package's entry point) defined in ``module``: then no module is imported by its name."""
    from ..core.controllers.registry import LoopError, find

    try:
        loop = find(part, kind)  # built-ins and entry points only
    except LoopError:
        return False
    return isinstance(module, str) and (loop.module == module or loop.module.startswith(module + "."))


def _set_path(cfg: dict, key: str, value) -> None:
    """Set the value at a path from :func:`_walk_strings` (dots and [i])."""
    import re

    node, parts = cfg, re.findall(r"[^.\[\]]+|\[\d+\]", key)
    for part in parts[:-1]:
        node = node[int(part[1:-1])] if part.startswith("[") else node[part]
    last = parts[-1]
    if last.startswith("["):
        node[int(last[1:-1])] = value
    else:
        node[last] = value


def _fail_row(row: dict, error: str) -> dict:
    return {**row, "error": f"cannot re-run: {error}", "status": "?", "metrics": "FAIL", "series": "FAIL",
            "max_diff": math.nan, "column": "", "problems": [], "seconds": 0.0}


def _series_row(root: Path, task: dict, series, exact: bool, tol: dict, limits: Limits,
                files: dict, loops: dict | None = None) -> tuple[dict, list]:
    """The series cells of the row and their problems; ``files`` gets timeseries.parquet's verdict
    (its columns, and its record of what the loops log against the re-run's ``loops``)."""
    ts_rel = f"{task['run']['path']}/{TIMESERIES}"
    try:
        inside(root, ts_rel, "file")
        present = True
    except Unsafe:
        present = False
    if not present and ts_rel in task.get("bad", ()):
        return {"series": "FAIL", "max_diff": math.nan, "column": ""}, \
            [f"series not compared: the archived {TIMESERIES} is damaged"]
    if not present:
        return {"series": "not archived", "max_diff": math.nan, "column": ""}, []
    if series is None:
        files[ts_rel] = ("fail", "no series re-run (the run failed)")
        return {"series": "FAIL", "max_diff": math.nan, "column": ""}, ["no series re-run (the run failed)"]
    try:
        s = compare_series(read_series(root, ts_rel, len(series["t"]), limits), series, exact, tol)
        archived_loops = parse_loop_outputs(read_parquet_kv(ts_rel, LOOPS_KEY, root=root), ts_rel)
        if archived_loops != (loops or {}):
            s["ok"] = False
            s["problems"].append(f"its record of the loops' columns and signals ({LOOPS_KEY}) is not the re-run's")
    except Exception as exc:  # noqa: BLE001 - an unreadable parquet is a mismatch, not a crash
        s = {"ok": False, "within": False, "max_diff": math.nan, "column": "",
             "problems": [f"cannot read {TIMESERIES}: {shown(exc, 160)}"]}
    files[ts_rel] = ("ok", "every column and its record of the loops re-run and compared") if s["ok"] \
        else ("fail", "differs from the re-run")
    problems = [f"series {p}" for p in s["problems"][:8]]
    if len(s["problems"]) > 8:
        problems.append(f"... and {len(s['problems']) - 8} more columns")
    return {"series": "same" if s["ok"] and not s["within"] else "within tol" if s["ok"] else "FAIL",
            "max_diff": s["max_diff"], "column": s["column"]}, problems


def _mcap(root: Path, task: dict, cfg_name: str, series, run_cfg, limits: Limits, identical: bool,
          loops: dict | None = None) -> tuple[str, str]:
    """The verdict on the run's archived run.mcap: written again from an identical re-run with the
    same writer (run code and mcap version) and compared byte for byte, else not verified."""
    from importlib.metadata import version

    from .mcapcheck import check_mcap

    run = task["run"]
    try:
        prov = limits.json_object(root, f"{run['path']}/provenance.json")
    except Unsafe as exc:
        return "fail", f"cannot be compared ({shown(exc, 120)})"
    if series is None or not identical:
        return "skip", ("not written again: the re-run is not identical (within tolerance, or failed), so its "
                        "MCAP cannot be compared byte for byte")
    if "code hash" in task.get("mode", ()) or prov.get("version_mcap") != version("mcap"):
        return "skip", (f"written by other code (run code or mcap {shown(prov.get('version_mcap'), 20)}, here "
                        f"{version('mcap')}): not compared byte for byte")
    try:
        text = read_inside(root, cfg_name, limits.max_config).decode("utf-8")
    except (Unsafe, UnicodeDecodeError) as exc:
        return "fail", f"cannot be compared ({shown(exc, 120)})"
    return check_mcap(root, run["path"], series, text, prov, run_cfg.output.log_rate_hz, loops)


def rerun_one(task: dict) -> dict:
    """Re-run one archived run from its config.yaml (in a worker process) and compare. The row's
    ``files`` says, per file of the run, ("ok" | "fail" | "skip", how) for what the re-run checked."""
    import yaml

    from ..experiment.runner import execute, failed_record, metrics_record
    from ..experiment.io.run_files import write_json, write_timeseries
    from .pack import LOOPS_DIR

    root, run = Path(task["root"]), task["run"]
    limits = Limits(**task.get("limits", {}))
    trust = bool(task.get("trust_code"))
    if trust:  # --run-archived-code: the archived sources of loops from outside wmr_exp are imported
        loops_dir = root / LOOPS_DIR
        if loops_dir.is_dir() and not loops_dir.is_symlink() and str(loops_dir) not in sys.path:
            sys.path.insert(0, str(loops_dir))
    row = {"path": run["path"], "error": "", "config": "ok", "config_note": "", "files": {}}
    files = row["files"]
    t0 = time.perf_counter()
    try:
        cfg, run_cfg_in, cfg_rel = archived_config(root, run, task.get("conf_dir", "code/src/conf"), limits, trust)
        archived = limits.json(root, f"{run['path']}/{METRICS}")
        if not isinstance(archived, dict):
            raise NotReRun(f"{METRICS}: not a JSON object")
    except (Unsafe, NotReRun) as exc:
        return _fail_row(row, shown(exc, 200))
    except Exception as exc:  # noqa: BLE001 - anything else unreadable: the run cannot be checked
        return _fail_row(row, f"{type(exc).__name__}: {shown(exc, 160)}")
    code = task.get("run_code_hash") or ""  # the archived source's hash, computed by the verifier
    if code:  # and the sources of loops from outside wmr_exp the run uses (modules only with trust)
        try:
            code = run_code_hash(run_cfg_in, base=code)
        except Exception as exc:  # noqa: BLE001 - a loop that does not import: the re-run says why
            row["code_note"] = f"its loops' code cannot be hashed ({type(exc).__name__}: {shown(exc, 100)})"
    claimed = task.get("claimed_code_hash")
    if code and claimed is not None and claimed != code:
        row["code_note"] = (f"made with code hash {shown(claimed, 80)[:16] or '?'} (its provenance.json), but the "
                            f"archived source hashes to {code[:16]} here: the archive does not hold this run's code")
    cfg_name = f"{run['path']}/{cfg_rel}"
    if code and run_id(cfg, code) != archived.get("run_id"):
        row["config"] = "FAIL"
        row["config_note"] = (f"{cfg_rel} is not the config this run was made from with the archived code "
                              "(its run_id does not match)")
        files[cfg_name] = ("fail", row["config_note"])
    elif code:
        files[cfg_name] = ("ok", "its run_id is the run's (this config with the archived code); re-run")
    quiet_cfg = copy.deepcopy(run_cfg_in)
    if not isinstance(quiet_cfg.get("output", {}), dict):
        quiet_cfg["output"] = {}
    quiet_cfg.setdefault("output", {})["mcap"] = False  # the re-run's MCAP, when compared, is written below
    out_root = Path(task["out"]).resolve()
    out_dir = (out_root / run["path"]).resolve()
    if not out_dir.is_relative_to(out_root):  # run["path"] is checked already; a second line of defence
        return _fail_row(row, "the run's path leaves the re-run folder")
    out_dir.mkdir(parents=True, exist_ok=True)
    series = run_cfg = loops = None
    try:
        run_cfg, sim = execute(quiet_cfg)
        rec = metrics_record(run_cfg, sim, 0.0)
        series, loops = sim.series, sim.loops
        write_timeseries(out_dir / TIMESERIES, sim.series, run_cfg.output.series_dtype, loops)
    except Exception as exc:  # noqa: BLE001 - a run that failed when archived should fail again
        rec = failed_record(cfg, shown(f"{type(exc).__name__}: {exc}", 200), 0.0)
    (out_dir / CONFIG).write_text(yaml.safe_dump(cfg, sort_keys=False))
    write_json(out_dir / METRICS, rec)
    exact, tol = task["exact"], task["tolerances"]
    problems = []
    status_ok = archived.get("status") == rec.get("status")
    row["status"] = str(archived.get("status")) if status_ok else f"{archived.get('status')}->{rec.get('status')}"
    if not status_ok:
        problems.append(f"status {shown(archived.get('status'), 20)} archived, {rec.get('status')} re-run"
                        + (f" ({shown(rec.get('error'), 200)})" if rec.get("error") else ""))
    mdiff = compare_metrics(archived, rec, exact, tol["metrics"])
    if mdiff:
        row["metrics"] = f"FAIL ({len(mdiff)})"
        problems += [f"metric {shown(k, 40)}: {shown(repr(a), 40)} archived, {b!r} re-run" for k, a, b in mdiff[:8]]
        if len(mdiff) > 8:
            problems.append(f"... and {len(mdiff) - 8} more metrics")
    else:
        exact_m = not compare_metrics(archived, rec, True, tol["metrics"])
        row["metrics"] = "same" if exact_m else "within tol"
    files[f"{run['path']}/{METRICS}"] = ("fail", "differs from the re-run") if mdiff or not status_ok else \
        ("ok", "every value re-run and compared (wall_time: a record of the machine)")
    cells, series_problems = _series_row(root, task, series, exact, tol, limits, files, loops)
    row.update(cells)
    problems += series_problems
    mcap_rel = f"{run['path']}/{MCAP}"
    if mcap_rel in task.get("listed", ()):
        files[mcap_rel] = _mcap(root, task, cfg_name, series, run_cfg, limits,
                                identical=cells["series"] == "same" and row["metrics"] == "same" and status_ok,
                                loops=loops)
        if files[mcap_rel][0] == "fail":
            problems.append(f"{MCAP}: {files[mcap_rel][1]}")
    if row["config_note"]:
        problems.insert(0, row["config_note"])
    if row.get("code_note"):
        problems.insert(0, row["code_note"])
    row.update(problems=problems, seconds=time.perf_counter() - t0)
    return row
