"""``--verify``: check every file an archive holds, re-run its runs, and say what was checked.

The archive is treated as hostile (:mod:`.guard`): tolerances and budget are the verifier's, and
every file is read bounded. Each file is then either re-derived and compared, or named as not
verified, or named as a record (:mod:`.ledger`): the checksums (``MANIFEST.sha256``) and the ZIP
container; ``archive.json`` against the run folders (:mod:`.index`); each ``metrics.parquet`` in
full (:mod:`.summary`); the source snapshot file by file against the commit or this checkout, and
``code/version.json`` (:mod:`.snapshot`); the generated files (:mod:`.derived`); each run's
overrides composed again into its config (:mod:`.runfiles`); each run re-run from its config
and its metrics, series and MCAP compared (:mod:`.rerun`); the report re-rendered
(:mod:`.report_check`). "verify: OK" means every file was checked (records aside); SIGTERM or
Ctrl-C stop the re-runs and remove the temporary folder.
"""

from __future__ import annotations

import math
import random
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

from ..experiment.identity import code_hash
from ..experiment.lifecycle import sigterm_raises, signal_number, signals_ignored
from ..names import LAYOUT, MCAP, METRICS, TIMESERIES
from . import derived, envinfo, snapshot, zipio
from .guard import TOLERANCES, Limits, Unsafe, inside, shown
from .index import check_files, check_index, read_index, read_runs, walk_files
from .ledger import Ledger
from .loop_packages import check_packages
from .pack import INDEX, MANIFEST, sha256_file
from .plan import over_budget, run_all, run_mode, tolerances
from .report_check import check_report
from .runfiles import check_run_files
from .summary import check_summary
from .unpack import Refused, unpack


def table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)])


def _diff(x) -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else "0" if x == 0 else f"{x:.2g}"


def verify(path, sample: int | None = None, seed: int = 0, jobs: int | None = None, exact: bool = False,
           rtol: float | None = None, atol: float | None = None, keep: Path | None = None,
           limits: Limits | None = None, trust_code: bool = False, out=None, err=None) -> int:
    """Verify an archive (ZIP or unpacked folder). Prints what was checked; returns 0 when every
    file was checked and matched, 1 on any mismatch or refusal, 2 for no such file, 3 when
    nothing failed but not every file could be checked (each is named), 128 + the signal when
    interrupted. ``trust_code``: re-run runs whose loops come from outside wmr_exp, importing the
    archived ``code/loops/`` (code from the archive: only for an archive you trust)."""
    out, err = out or sys.stdout, err or sys.stderr
    limits = limits or Limits()
    t0 = time.perf_counter()
    path = Path(path)
    if not path.exists():
        print(f"wmr_exp.archive: {path}: no such file or folder", file=err)
        return 2
    if not (path.is_dir() or path.is_file()):
        print(f"wmr_exp.archive: {path}: not a file or a folder", file=err)
        return 2
    work = None
    try:
        with sigterm_raises():
            work = Path(tempfile.mkdtemp(prefix="wmr_exp_verify_"))
            return _verify(path, work, sample, seed, jobs, exact, tolerances(rtol, atol), limits, keep, trust_code,
                           out, err, t0)
    except KeyboardInterrupt as exc:
        signum = signal_number(exc)
        print(f"\nverify: interrupted ({signal.Signals(signum).name}); nothing was verified, "
              f"the temporary folder is removed", file=out, flush=True)
        return 128 + signum
    finally:
        if work is not None:
            with signals_ignored():
                shutil.rmtree(work, ignore_errors=True)


def _open(path: Path, work: Path, limits: Limits, out, say):
    """(root, unpacked, container problems, sha256) or an exit code after a one-line refusal."""
    if path.is_dir():
        return path.absolute(), None, [], "(a folder)"
    container = zipio.container_problems(path)
    if container and container[0].startswith("not a readable ZIP"):
        print(f"verify: FAILED: {shown(path, 200)} is not a readable ZIP ({shown(container[0], 160)})", file=out)
        return 1
    root = work / "archive"
    root.mkdir()
    say(f"wmr_exp.archive: unpacking {path} ...")
    try:
        unpacked = unpack(path, root, limits, MANIFEST, INDEX)
    except Refused as exc:
        print(f"verify: FAILED: {shown(path, 200)} not unpacked: {exc}", file=out)
        return 1
    return root, unpacked, container, sha256_file(path)


def _conf_same(src: dict[str, bytes]) -> str:
    """"" when the archived conf/ is this checkout's, byte for byte; else why not."""
    theirs = {k: v for k, v in src.items() if k.startswith("conf/")}
    ours = {k: v for k, v in envinfo.source_files().items() if k.startswith("conf/")}
    if set(theirs) != set(ours) or any(ours[k].read_bytes() != v for k, v in theirs.items()):
        return "the archive's conf/ is not this checkout's (check out the commit the runs name and verify there)"
    return ""


def _verify(path, work, sample, seed, jobs, exact, tol, limits, keep, trust_code, out, err, t0) -> int:
    say = lambda msg: print(msg, file=err, flush=True)  # noqa: E731
    opened = _open(path, work, limits, out, say)
    if isinstance(opened, int):
        return opened
    root, unpacked, container, archive_sha = opened
    say("wmr_exp.archive: checking checksums ...")
    ledger = Ledger()
    bad_files, listed = check_files(root, unpacked, limits)
    ledger.files = set(listed) | {MANIFEST}
    for name, why in bad_files.items():
        ledger.fail(name, why)
    ledger.ok(MANIFEST, "every file it lists is there and matches; none added")
    index, doc, index_problems = read_index(root, limits)
    for p in index_problems:
        ledger.fail(INDEX, p.removeprefix(f"{INDEX}: "))
    views = read_runs(root, index, limits)
    chosen = list(range(len(index["runs"])))
    if sample is not None and sample < len(chosen):
        chosen = sorted(random.Random(seed).sample(chosen, sample))
    why = over_budget([views[index["runs"][i]["path"]] for i in chosen], limits)
    if why:  # before anything is simulated (or printed): one line
        print(f"verify: FAILED: {shown(path, 200)}: {why}: nothing re-run", file=out)
        return 1
    zip_note = ""
    if unpacked is not None and not container:
        streams, zip_note = zipio.payload_problems(path, index["zlib"])
        container += streams
    if not index["runs"] and not index["sweeps"] and not index_problems:
        ledger.fail(INDEX, "lists no sweeps and no runs: nothing can be re-run")

    # ------------------------------------------------ header: code and environment
    def archived_json(rel: str) -> dict:
        try:
            return limits.json_object(root, rel)
        except Unsafe as exc:
            ledger.fail(rel, str(exc))
            return {}

    archived_env, version = archived_json(derived.ENV), archived_json(snapshot.VERSION)
    now_env, now_code, now_hash = envinfo.environment(), envinfo.code_state(), code_hash()
    src = snapshot.read_snapshot(root, limits, ledger)
    snap = envinfo.snapshot_code_hash(src) if any(k.startswith("wmr_exp/") for k in src) else None
    plain = [v for v in views.values() if v.prov is not None and not any(k.startswith("loop_") for k in v.prov)]
    code_ok = snap is not None and all(v.prov.get("code_hash") == snap for v in plain)
    print(f"archive: {shown(path, 200)}  (sha256 {archive_sha}; {len(listed)} files; created {index['created']}; "
          f"options {', '.join(f'{k}={v}' for k, v in sorted(index['options'].items())) or '-'})", file=out)
    print(f"code:    archived commit {shown(version.get('git_commit', '?'), 40)[:12]}"
          f"{' (dirty)' if version.get('git_dirty') is True else ''}, now {now_code['git_commit'][:12]}"
          f"{' (dirty)' if now_code['git_dirty'] else ''}", file=out)
    if snap is None:
        print("         archived source: none in code/src/wmr_exp: the code of the runs cannot be established",
              file=out)
        ledger.fail(snapshot.SRC, "no archived source: the code of the runs cannot be established")
    else:
        whose = "the runs'" if code_ok else "NOT the runs'"
        print(f"         run code in code/src/ hashes to {snap[:16]} here ({whose} "
              f"code hash; this checkout's: {'the same' if snap == now_hash else now_hash[:16]})", file=out)
        print(f"         snapshot: {snapshot.check_files(src, version, root, limits, code_ok, ledger)}", file=out)
        snapshot.check_version(version, src, snap, views, snapshot.loop_hashes(root, limits, ledger), ledger)
    check_packages(root, version, limits, ledger)
    diffs = envinfo.differences(archived_env, now_env) if archived_env else [("environment.json", "missing", "")]
    numeric = {k.removeprefix("packages.") for k in envinfo.NUMERIC_KEYS}
    print("environment differences (archived -> now):" if diffs else "environment: the same as when packed", file=out)
    for k, a, b in diffs[:40]:
        tag = "  [numeric: tolerances apply]" if k.removeprefix("packages.") in numeric else ""
        print(f"    {shown(k, 40)}: {shown(a, 60)} -> {shown(b, 60)}{tag}", file=out)
    if len(diffs) > 40:
        print(f"    ... and {len(diffs) - 40} more", file=out)
    print(f"tolerances (the verifier's own; --rtol/--atol): series float32 rtol {tol['series_float32']['rtol']:g} "
          f"atol {tol['series_float32']['atol']:g}, float64 rtol {tol['series_float64']['rtol']:g} atol "
          f"{tol['series_float64']['atol']:g}; metrics rtol {tol['metrics']['rtol']:g} atol "
          f"{tol['metrics']['atol']:g}", file=out)
    if index.get("tolerances") not in (None, TOLERANCES):
        print("    note: archive.json states other tolerances: ignored (an archive does not choose how it is checked)",
              file=out)
    print(f"budget (the verifier's own; --max-run-samples/--max-total): {limits.max_run_samples:.3g} samples a run, "
          f"{limits.max_total:.3g} in all", file=out)

    # ------------------------------------------------ files
    print("", file=out)
    print("ZIP container: " + ("n/a (a folder)" if unpacked is None else "FAIL" if container else "canonical"),
          file=out)
    for c in container[:20]:
        print(f"    FAIL {shown(c, 200)}", file=out)
    if len(container) > 20:
        print(f"    ... and {len(container) - 20} more", file=out)
    if zip_note:
        print(f"    note: {zip_note}", file=out)
    sums = f"{len(bad_files)} of {len(listed)} files FAIL" if bad_files \
        else f"all {len(listed)} files match MANIFEST.sha256"
    print(f"checksums: {sums}", file=out)
    sizes = {}
    for name in listed:
        try:
            sizes[name] = inside(root, name, "file").stat().st_size
        except Unsafe:
            pass
    if doc:
        check_index(doc, index, views, listed, sizes, ledger)
        derived.check_derived(root, doc, version, archived_env, src, sizes, limits, ledger)
    derived.check_environment(root, archived_env, limits, ledger)
    derived.check_inputs(index["runs"], views, root, ledger)
    for s in index["sweeps"]:
        check_summary(root, s, views, limits, ledger)
    conf_same = _conf_same(src)
    opts = doc.get("options") if isinstance(doc.get("options"), dict) else {}
    left_out = ({TIMESERIES, MCAP, LAYOUT} if opts.get("summary_only") is True else set()) | \
        ({MCAP, LAYOUT} if opts.get("mcap") is False else set())
    for v in views.values():
        check_run_files(root, v, limits, conf_same, ledger, left_out)
    try:
        files, _ = walk_files(inside(root, "sweeps", "dir"))
        found = {f"sweeps/{rel.rsplit('/', 1)[0]}" for rel in files
                 if rel.endswith("/" + METRICS) and "/.hydra/" not in rel}
    except Unsafe:
        found = set()
    for extra in sorted(found - set(views)):
        ledger.fail(f"{extra}/{METRICS}", f"a run not in {INDEX}")

    # ------------------------------------------------ re-runs
    runs = index["runs"]
    out_root = Path(keep) if keep is not None else work / "rerun"
    tasks = []
    for i in chosen:
        run = runs[i]
        prov = views[run["path"]].prov or {}
        mode = run_mode(prov, archived_env, now_env, snap != now_hash)
        tasks.append({"root": str(root), "run": run, "out": str(out_root), "exact": exact or not mode,
                      "tolerances": tol, "mode": mode, "run_code_hash": snap or "",
                      "claimed_code_hash": str(prov.get("code_hash", run["code_hash"])),
                      "trust_code": trust_code, "conf_dir": "code/src/conf", "limits": asdict(limits),
                      "bad": sorted(f for f in bad_files if f.startswith(run["path"] + "/")),
                      "listed": sorted(f for f in listed if f.startswith(run["path"] + "/"))})
    print("", file=out)
    what = f"{len(tasks)} of {len(runs)} runs (sample, seed {seed})" if len(tasks) < len(runs) \
        else f"all {len(runs)} runs"
    say(f"wmr_exp.archive: re-running {what} ...")
    rows = run_all(tasks, jobs, say)
    table_rows, notes, failed_runs = [], [], 0
    for task, row in zip(tasks, rows):
        run = task["run"]
        for name, (verdict, how) in row.get("files", {}).items():
            {"ok": ledger.ok, "fail": ledger.fail, "skip": ledger.skip}[verdict](name, how)
        problems = ([f"file {f}: {bad_files[f]}" for f in task["bad"]] + row["problems"]
                    + ([row["error"]] if row.get("error") else []))
        if row.get("error"):
            for name in task["listed"]:
                if name.endswith(("/config.yaml", "/" + METRICS, "/timeseries.parquet", "/run.mcap")):
                    ledger.fail(name, "its run cannot be re-run")
        mode = "exact" if not task["mode"] or exact else "tol: " + ",".join(task["mode"])
        table_rows.append([shown(run["path"].removeprefix("sweeps/"), 100), "FAIL" if task["bad"] else "ok",
                           shown(row["status"], 30), row["config"], row["metrics"], row["series"],
                           _diff(row["max_diff"]) + (f" ({shown(row['column'], 20)})"
                                                     if row.get("column") and row["max_diff"] else ""), mode])
        if problems:
            notes.append((run["path"], problems))
            failed_runs += 1
    for i in sorted(set(range(len(runs))) - set(chosen)):
        for name in (f for f in listed if f.startswith(runs[i]["path"] + "/")):
            if name.endswith(("/config.yaml", "/" + METRICS, "/timeseries.parquet", "/run.mcap")):
                ledger.skip(name, f"not re-run (--sample {sample}, seed {seed}): verify without --sample")
    print(table(table_rows, ["run", "files", "status", "config", "metrics", "series", "max|diff|", "mode"]), file=out)
    print("\ncomparison: 'exact' rows must be identical (np.array_equal, NaN==NaN; metrics ==); 'tol' rows "
          "(code or numeric environment differs, named) within the verifier's tolerances above", file=out)
    for run_path, problems in notes[:200]:
        print(f"\n{shown(run_path, 120)}:", file=out)
        for p in problems[:20]:
            print(f"    {shown(p, 300)}", file=out)

    # ------------------------------------------------ the report, then what was checked
    ready = "" if sample is None or sample >= len(runs) else "with --sample, not every file it reads was checked"
    if not ready and any(v.why for v in views.values()):
        ready = "some of the runs' files it reads were not read by the verifier (named above)"
    print("", file=out)
    for s in index["sweeps"]:
        if not ready and any(n.startswith(f"{s['path']}/metrics.parquet") for n in ledger.failed):
            ready = "its metrics.parquet failed"
        say(f"wmr_exp.archive: the report of {s['name']} ...")
        print(f"report {shown(s['name'], 60)}: {check_report(root, s, src, archived_env, ready, work, ledger)}",
              file=out)
    ledger.close()
    print(f"\nfiles: {len(ledger.checked)} checked, {len(ledger.failed)} FAIL, {len(ledger.unchecked)} not verified, "
          f"{len(ledger.records)} records (shown as they are)", file=out)
    for line in ledger.lines():
        print(line, file=out)
    dt = time.perf_counter() - t0
    if ledger.failed or container or failed_runs:
        print(f"\nverify: FAILED ({len(ledger.failed)} files, {failed_runs} of {len(tasks)} re-runs, "
              f"{len(container)} container problems) in {dt:.1f} s", file=out)
        return 1
    if ledger.unchecked:
        print(f"\nverify: NOT VERIFIED IN FULL: nothing failed, but {len(ledger.unchecked)} files could not be "
              f"checked (named above as NOT VERIFIED); {len(tasks)} of {len(runs)} runs re-run and matched, "
              f"in {dt:.1f} s", file=out)
        return 3
    print(f"\nverify: OK (every file checked: {len(ledger.checked)} files, {len(ledger.records)} records shown as "
          f"they are; {len(tasks)} of {len(runs)} runs re-run and matched) in {dt:.1f} s", file=out)
    return 0
