"""``--verify``: check every checksum, re-run the runs from their configs, compare with the archive."""

from __future__ import annotations

import copy
import json
import math
import os
import random
import re
import shutil
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

from ..experiment.identity import code_hash
from ..names import METRICS, PROVENANCE
from . import envinfo, zipio
from .pack import INDEX, MANIFEST, SUMMARY, TOLERANCES, sha256_file
from .rerun import rerun_one, same_number

MANIFEST_LINE = re.compile(r"^([0-9a-f]{64})  (.+)$")


# ---------------------------------------------------------------- the archive as files

def _extract(zip_path: Path, dest: Path) -> dict[str, str]:
    """Write every readable entry under ``dest``; return {name: error} for those that are not."""
    corrupt = {}
    for name, data, error in zipio.read_entries(zip_path):
        if data is None:
            corrupt[name] = error
            continue
        target = dest / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    return corrupt


def check_files(root: Path, corrupt: dict[str, str]) -> tuple[dict[str, str], int]:
    """{archive path: problem} for every file that does not match MANIFEST.sha256; and the file count."""
    bad = {name: f"unreadable in the ZIP ({err})" for name, err in corrupt.items()}
    manifest = root / MANIFEST
    if not manifest.is_file():
        bad[MANIFEST] = "missing: nothing can be checked"
        return bad, 0
    listed = {}
    for i, line in enumerate(manifest.read_text(errors="replace").splitlines(), 1):
        m = MANIFEST_LINE.match(line)
        if not m:
            bad[f"{MANIFEST}:{i}"] = f"malformed line {line[:60]!r}"
            continue
        if m.group(2) in listed:
            bad[f"{MANIFEST}:{i}"] = f"{m.group(2)} listed twice"
        listed[m.group(2)] = m.group(1)
    present = {p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()}
    for name, digest in sorted(listed.items()):
        if name in bad:
            continue
        path = root / name
        if name not in present:
            bad[name] = "missing"
        elif sha256_file(path) != digest:
            bad[name] = "checksum mismatch (SHA-256 differs from MANIFEST.sha256)"
    for name in sorted(present - set(listed) - {MANIFEST}):
        bad.setdefault(name, "not in MANIFEST.sha256 (an added file)")
    return bad, len(listed)


def check_summaries(root: Path, index: dict) -> list[tuple[str, str]]:
    """Each sweep's metrics.parquet against its runs' metrics.json: (sweep, problem)."""
    import pandas as pd

    out = []
    for s in index.get("sweeps", []):
        path = root / s["path"] / SUMMARY
        try:
            df = pd.read_parquet(path)
        except Exception as exc:  # noqa: BLE001
            out.append((s["name"], f"{SUMMARY} unreadable: {type(exc).__name__}: {exc}"))
            continue
        runs = {r["run_dir"]: r for r in index.get("runs", []) if r["sweep"] == s["name"]}
        rows = set(df["run_dir"].astype(str))
        if rows != set(runs):
            out.append((s["name"], f"{SUMMARY} rows ({len(rows)}) are not the archived runs ({len(runs)})"))
        for _, row in df.iterrows():
            rd = str(row["run_dir"])
            try:
                rec = json.loads((root / s["path"] / rd / METRICS).read_text())
            except (OSError, ValueError):
                continue
            for k, v in rec.items():
                if k not in df.columns or k == "error":
                    continue
                cell = row[k]
                cell = None if cell is pd.NA else (cell.item() if hasattr(cell, "item") else cell)
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    same = cell is not None and same_number(float(v), float(cell), True, 0, 0)
                else:
                    same = str(cell) == str(v)
                if not same:
                    out.append((s["name"], f"{rd}: {k} is {cell!r} in {SUMMARY}, {v!r} in {METRICS}"))
    return out


def _load(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}


def run_mode(prov: dict, archived_env: dict, now_env: dict, now_code: str) -> list[str]:
    """What differs between the run's code and environment and now (empty: identity expected)."""
    diffs = []
    if prov.get("code_hash", "?") != now_code:
        diffs.append("code hash")
    if prov.get("python", archived_env.get("python")) != now_env["python"]:
        diffs.append("python")
    for p in envinfo.NUMERIC_PACKAGES:
        then = prov.get(f"version_{p}", archived_env.get("packages", {}).get(p))
        if then != now_env["packages"].get(p):
            diffs.append(p)
    for k in ("implementation", "machine", "libc", "cpu", "cpu_features_sha256"):
        if archived_env.get(k) != now_env.get(k):
            diffs.append(k)
    return diffs


def _fmt_diff(x: float) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return "0" if x == 0 else f"{x:.2g}"


def table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)])


# ---------------------------------------------------------------- verify

def verify(path, sample: int | None = None, seed: int = 0, jobs: int | None = None, exact: bool = False,
           rtol: float | None = None, atol: float | None = None, keep: Path | None = None,
           out=None, err=None) -> int:
    """Verify an archive (ZIP or unpacked folder). Prints the report; returns 0 if all matched, else 1."""
    out, err = out or sys.stdout, err or sys.stderr
    t0 = time.perf_counter()
    path = Path(path)
    if not path.exists():
        print(f"wmr_exp.archive: {path}: no such file or folder", file=err)
        return 2
    work = Path(tempfile.mkdtemp(prefix="wmr_exp_verify_"))
    try:
        return _verify(path, work, sample, seed, jobs, exact, rtol, atol, keep, out, err, t0)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _verify(path, work, sample, seed, jobs, exact, rtol, atol, keep, out, err, t0) -> int:
    say = lambda msg: print(msg, file=err, flush=True)  # noqa: E731
    failures: list[str] = []
    container: list[str] = []
    corrupt: dict[str, str] = {}
    if path.is_dir():
        root = path
        archive_sha = "(a folder)"
    else:
        archive_sha = sha256_file(path)
        container = zipio.container_problems(path)
        root = work / "archive"
        root.mkdir()
        if container and container[0].startswith("not a readable ZIP"):
            print(f"archive: {path}\nZIP container: FAIL {container[0]}\n\nverify: FAILED (the ZIP cannot be read)",
                  file=out)
            return 1
        say(f"wmr_exp.archive: unpacking {path} ...")
        corrupt = _extract(path, root)
    say("wmr_exp.archive: checking checksums ...")
    bad_files, n_listed = check_files(root, corrupt)
    index = _load(root / INDEX)
    zip_note = ""
    if not path.is_dir() and not container:
        streams, zip_note = zipio.payload_problems(path, str(index.get("zip", {}).get("zlib", "")))
        container += streams
    if not index.get("runs") and not index.get("sweeps"):
        failures.append(f"{INDEX} missing or unreadable: the runs cannot be re-run")
    tol = copy.deepcopy(index.get("tolerances") or TOLERANCES)
    for t in tol.values():
        t["rtol"] = t["rtol"] if rtol is None else rtol
        t["atol"] = t["atol"] if atol is None else atol

    # ------------------------------------------------ header: code and environment
    archived_env = _load(root / "environment" / "environment.json")
    archived_code = _load(root / "code" / "version.json")
    now_env = envinfo.environment()
    now_code = envinfo.code_state()
    print(f"archive: {path}  (sha256 {archive_sha}; {n_listed} files; created {index.get('created', '?')}; "
          f"options {json.dumps(index.get('options', {}), sort_keys=True)})", file=out)
    print(f"code:    archived commit {archived_code.get('git_commit', '?')[:12]}"
          f"{' (dirty)' if archived_code.get('git_dirty') else ''}, now {now_code['git_commit'][:12]}"
          f"{' (dirty)' if now_code['git_dirty'] else ''}", file=out)
    run_hashes = archived_code.get("runs", {}).get("code_hashes", {})
    same_code = [h for h in run_hashes if h == now_code["code_hash"]]
    print(f"         code hash now {now_code['code_hash'][:16]}; the runs' code hashes: "
          + ", ".join(f"{h[:16]} ({n} runs{', same as now' if h in same_code else ', DIFFERENT from now'})"
                      for h, n in run_hashes.items()), file=out)
    src = {p.relative_to(root / "code" / "src").as_posix(): p.read_bytes()
           for p in (root / "code" / "src").rglob("*") if p.is_file()} if (root / "code" / "src").is_dir() else {}
    if src:
        snap = envinfo.snapshot_code_hash(src)
        print(f"         archived source code/src/: code hash {snap[:16]}"
              f" ({'the code of every run' if set(run_hashes) == {snap} else 'not the code of every run'})",
              file=out)
    diffs = envinfo.differences(archived_env, now_env) if archived_env else [("environment.json", "missing", "")]
    numeric = {k.removeprefix("packages.") for k in envinfo.NUMERIC_KEYS}
    if diffs:
        print("environment differences (archived -> now):", file=out)
        for k, a, b in diffs:
            tag = "  [numeric: tolerances apply]" if k.removeprefix("packages.") in numeric else ""
            print(f"    {k}: {a} -> {b}{tag}", file=out)
    else:
        print("environment: the same as when packed", file=out)
    frozen = (root / "environment" / "pip-freeze.txt")
    if frozen.is_file():
        then = set(frozen.read_text().splitlines())
        now = set(envinfo.pip_freeze().splitlines())
        changed = sorted({line.split("==")[0].split(" @ ")[0] for line in then ^ now if line and not line.startswith("#")})
        if changed:
            print(f"    pip freeze differs in {len(changed)} packages: {', '.join(changed[:12])}"
                  f"{' ...' if len(changed) > 12 else ''}", file=out)

    # ------------------------------------------------ files and summaries
    print("", file=out)
    if container:
        print("ZIP container:", file=out)
        for c in container:
            print(f"    FAIL {c}", file=out)
        failures += [f"ZIP container: {c}" for c in container]
    else:
        print("ZIP container: canonical" if not path.is_dir() else "ZIP container: n/a (a folder)", file=out)
    if zip_note:
        print(f"    note: {zip_note}", file=out)
    if bad_files:
        print(f"checksums: {len(bad_files)} of {n_listed} files FAIL:", file=out)
        for name, why in sorted(bad_files.items()):
            print(f"    FAIL {name}: {why}", file=out)
        failures += [f"file {name}: {why}" for name, why in bad_files.items()]
    else:
        print(f"checksums: all {n_listed} files match MANIFEST.sha256", file=out)
    summaries = check_summaries(root, index) if index else []
    for sweep, problem in summaries:
        print(f"    FAIL sweep {sweep}: {problem}", file=out)
        failures.append(f"sweep {sweep}: {problem}")
    if index and not summaries:
        print(f"summaries: every sweep's {SUMMARY} agrees with its runs' {METRICS}", file=out)

    # ------------------------------------------------ re-runs
    runs = index.get("runs", [])
    found = {p.parent.relative_to(root).as_posix() for p in (root / "sweeps").rglob(METRICS)
             if ".hydra" not in p.parts} if (root / "sweeps").is_dir() else set()
    for extra in sorted(found - {r["path"] for r in runs}):
        failures.append(f"run {extra}: present but not in {INDEX}")
        print(f"    FAIL run {extra}: present but not in {INDEX}", file=out)
    chosen = list(range(len(runs)))
    if sample is not None and sample < len(runs):
        chosen = sorted(random.Random(seed).sample(chosen, sample))
    now_hash = code_hash()
    tasks = []
    for i in chosen:
        run = runs[i]
        prov = _load(root / run["path"] / PROVENANCE)
        mode = run_mode(prov, archived_env, now_env, now_hash)
        tasks.append({"root": str(root), "run": run, "out": str(keep or work / "rerun"),
                      "exact": exact or not mode, "tolerances": tol, "mode": mode,
                      "run_code_hash": prov.get("code_hash", run.get("code_hash", "")),
                      "bad": sorted(f for f in bad_files if f.startswith(run["path"] + "/"))})
    print("", file=out)
    what = f"{len(tasks)} of {len(runs)} runs (sample, seed {seed})" if len(tasks) < len(runs) else f"all {len(runs)} runs"
    say(f"wmr_exp.archive: re-running {what} ...")
    rows = _run_all(tasks, jobs, say)
    table_rows, notes = [], []
    for task, row in zip(tasks, rows):
        run = task["run"]
        files_bad = [f for f in bad_files if f.startswith(run["path"] + "/")]
        mode = ("exact" if not task["mode"] or exact else "tol: " + ",".join(task["mode"]))
        table_rows.append([run["path"].removeprefix("sweeps/"), "FAIL" if files_bad else "ok", row["status"],
                           row["config"], row["metrics"], row["series"],
                           _fmt_diff(row["max_diff"]) + (f" ({row['column']})" if row.get("column") and row["max_diff"] else ""),
                           mode])
        problems = ([f"file {f}: {bad_files[f]}" for f in files_bad] + row["problems"]
                    + ([row["error"]] if row.get("error") else []))
        if problems:
            notes.append((run["path"], problems))
            failures.append(f"run {run['path']}")
    print(table(table_rows, ["run", "files", "status", "config", "metrics", "series", "max|diff|", "mode"]), file=out)
    print(f"\ncomparison: 'exact' rows must be identical (np.array_equal, NaN==NaN; metrics ==); 'tol' rows "
          f"(code or numeric environment differs, named) within: series float32 columns rtol "
          f"{tol['series_float32']['rtol']:g} atol {tol['series_float32']['atol']:g}, float64 columns rtol "
          f"{tol['series_float64']['rtol']:g} atol {tol['series_float64']['atol']:g}; metrics rtol "
          f"{tol['metrics']['rtol']:g} atol {tol['metrics']['atol']:g}", file=out)
    for run_path, problems in notes:
        print(f"\n{run_path}:", file=out)
        for p in problems:
            print(f"    {p}", file=out)
    dt = time.perf_counter() - t0
    if failures:
        n_runs_bad = sum(1 for f in failures if f.startswith("run "))
        n_files_bad = len(bad_files)
        print(f"\nverify: FAILED ({n_files_bad} files, {n_runs_bad} of {len(tasks)} re-runs, "
              f"{len(container)} container and {len(summaries)} summary problems) in {dt:.1f} s", file=out)
        return 1
    print(f"\nverify: OK ({n_listed} files match; {len(tasks)} of {len(runs)} runs re-run and matched) "
          f"in {dt:.1f} s", file=out)
    return 0


def _run_all(tasks: list[dict], jobs: int | None, say) -> list[dict]:
    if not tasks:
        return []
    jobs = jobs or min(os.cpu_count() or 1, len(tasks))
    if jobs <= 1 or len(tasks) < 16:
        rows = []
        for k, t in enumerate(tasks, 1):
            rows.append(rerun_one(t))
            say(f"  [{k}/{len(tasks)}] {t['run']['path']}: {_brief(rows[-1])}")
        return rows
    rows: list[dict | None] = [None] * len(tasks)
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as ex:
        futures = {ex.submit(rerun_one, t): i for i, t in enumerate(tasks)}
        for k, fut in enumerate(as_completed(futures), 1):
            i = futures[fut]
            try:
                rows[i] = fut.result()
            except Exception as exc:  # noqa: BLE001 - a crashed worker is a failed check
                rows[i] = {"path": tasks[i]["run"]["path"], "status": "?", "config": "?", "metrics": "FAIL",
                           "series": "FAIL", "max_diff": math.nan, "column": "",
                           "problems": [f"re-run crashed: {type(exc).__name__}: {exc}"], "error": ""}
            say(f"  [{k}/{len(tasks)}] {tasks[i]['run']['path']}: {_brief(rows[i])}")
    return rows  # type: ignore[return-value]


def _brief(row: dict) -> str:
    return "ok" if not row["problems"] and not row.get("error") else "MISMATCH"
