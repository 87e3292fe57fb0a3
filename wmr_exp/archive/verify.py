"""``--verify``: check every checksum, re-run the runs from their configs, compare with the archive.

The archive is treated as hostile (see :mod:`.guard`): the tolerances and limits are the
verifier's; the code the runs were made with is established here, by hashing the archived
source ``code/src/`` and checking it against every run's ``provenance.json`` and ``run_id``
(what ``code/version.json`` claims is checked, not believed); every path ``archive.json`` names
must be inside the unpacked tree; a ZIP is unpacked within size and ratio limits
(:mod:`.unpack`); a re-run reads only files inside the archive and resolves no interpolation
(:mod:`.rerun`). SIGTERM or Ctrl-C stop the re-runs and remove the temporary folder.
"""

from __future__ import annotations

import math
import os
import random
import shutil
import signal
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from multiprocessing import get_context
from pathlib import Path

from ..experiment.identity import code_hash
from ..experiment.lifecycle import die_with_parent, sigterm_raises, signal_number, signals_ignored
from ..names import HYDRA_DIR, METRICS, PROVENANCE, SUMMARY
from . import envinfo, zipio
from .guard import TOLERANCES, Limits, Unsafe, check_rel, inside, load_json, read_bounded, shown
from .pack import INDEX, MANIFEST, sha256_file
from .rerun import rerun_one, same_number
from .unpack import Refused, parse_manifest, unpack


# ---------------------------------------------------------------- the archive as files

def _walk_files(root: Path) -> tuple[dict[str, Path], dict[str, str]]:
    """Regular files below ``root`` (relative POSIX path -> path), and what else is there
    (symbolic links, devices: not followed, not read)."""
    files, odd = {}, {}
    for folder, dirs, names in os.walk(root):
        base = Path(folder)
        for d in list(dirs):
            if (base / d).is_symlink():
                odd[(base / d).relative_to(root).as_posix()] = "a symbolic link (not followed)"
                dirs.remove(d)
        for name in names:
            p = base / name
            rel = p.relative_to(root).as_posix()
            if p.is_symlink():
                odd[rel] = "a symbolic link (not followed)"
            elif p.is_file():
                files[rel] = p
            else:
                odd[rel] = "not a regular file"
    return files, odd


def check_files(root: Path, unpacked=None, limits: Limits = Limits()) -> tuple[dict[str, str], int]:
    """{archive path: problem} for every file that does not match MANIFEST.sha256; and the number
    of files it lists. ``unpacked``: what :func:`.unpack.unpack` wrote (digests computed on the
    way); for a folder the files are hashed here (symbolic links are reported, not followed)."""
    if unpacked is not None:
        bad = dict(unpacked.bad)
        digests = unpacked.digests
        listed, problems = unpacked.listed, unpacked.manifest_problems
    else:
        files, bad = _walk_files(root)
        if MANIFEST not in files:
            bad[MANIFEST] = "missing: nothing can be checked"
            return bad, 0
        try:
            listed, problems = parse_manifest(read_bounded(files[MANIFEST], limits.max_text).decode("utf-8", "replace"))
        except Unsafe as exc:
            bad[MANIFEST] = str(exc)
            return bad, 0
        digests = {rel: sha256_file(p) for rel, p in files.items() if rel in listed}
        digests.update({rel: "" for rel in files if rel not in listed})
    bad.update(problems)
    for name, digest in sorted(listed.items()):
        if name in bad:
            continue
        if name not in digests:
            bad[name] = "missing"
        elif digests[name] != digest:
            bad[name] = "checksum mismatch (SHA-256 differs from MANIFEST.sha256)"
    for name in sorted(set(digests) - set(listed) - {MANIFEST}):
        bad.setdefault(name, "not in MANIFEST.sha256 (an added file)")
    return bad, len(listed)


def read_index(root: Path, limits: Limits) -> tuple[dict, list[str]]:
    """archive.json, checked field by field: (normalised index, problems). Every path in it must
    be what the packer writes (``sweeps/NAME``, ``sweeps/NAME/RUN``, ``inputs/...``) and safe."""
    empty = {"created": "?", "options": {}, "zlib": "", "sweeps": [], "runs": []}
    try:
        doc, why = load_json(inside(root, INDEX, "file"), limits.max_text)
    except Unsafe as exc:
        return empty, [f"{INDEX}: {exc}"]
    if doc is None:
        return empty, [f"{INDEX}: {why}"]
    if not isinstance(doc, dict):
        return empty, [f"{INDEX}: not a JSON object"]
    problems = []
    for key, kind in (("options", dict), ("zip", dict), ("sizes", dict), ("sweeps", list), ("runs", list)):
        if key in doc and not isinstance(doc[key], kind):
            problems.append(f"{INDEX}: {key} is not {'an object' if kind is dict else 'a list'}")
    index = dict(empty)
    index["created"] = shown(doc.get("created", "?"), 40)
    index["options"] = {shown(k, 30): shown(v, 30) for k, v in doc["options"].items()} \
        if isinstance(doc.get("options"), dict) else {}
    index["tolerances"] = doc.get("tolerances")
    zip_info = doc.get("zip")
    index["zlib"] = str(zip_info.get("zlib", "")) if isinstance(zip_info, dict) else ""
    sweeps = doc.get("sweeps", [])
    sweeps = sweeps if isinstance(sweeps, list) else []
    names = set()
    for i, s in enumerate(sweeps):
        try:
            if not isinstance(s, dict) or not isinstance(s.get("name"), str):
                raise Unsafe("not an object with a name")
            path = check_rel(f"sweeps/{s['name']}")
            if s.get("path") != path or "/" in s["name"] or s["name"] in names:
                raise Unsafe(f"path must be sweeps/NAME, once per sweep (is {shown(repr(s.get('path')), 60)})")
        except Unsafe as exc:
            problems.append(f"{INDEX}: sweeps[{i}]: {exc}")
            continue
        names.add(s["name"])
        index["sweeps"].append({"name": s["name"], "path": path})
    runs = doc.get("runs", [])
    runs = runs if isinstance(runs, list) else []
    for i, r in enumerate(runs):
        try:
            if not isinstance(r, dict) or not all(isinstance(r.get(k), str) for k in ("sweep", "run_dir", "path")):
                raise Unsafe("not an object with the strings sweep, run_dir and path")
            if r["sweep"] not in names:
                raise Unsafe(f"sweep {shown(repr(r['sweep']), 40)} is not one of the archive's sweeps")
            path = check_rel(f"sweeps/{r['sweep']}/{check_rel(r['run_dir'])}")
            if r["path"] != path:
                raise Unsafe(f"path must be sweeps/SWEEP/RUN_DIR (is {shown(repr(r['path']), 60)})")
            inputs = r.get("inputs", {})
            if not isinstance(inputs, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                       for k, v in inputs.items()):
                raise Unsafe("inputs is not a mapping of strings")
            for v in inputs.values():
                if not check_rel(v).startswith("inputs/"):
                    raise Unsafe(f"an input outside inputs/: {shown(repr(v), 60)}")
        except Unsafe as exc:
            problems.append(f"{INDEX}: runs[{i}]: {exc}")
            continue
        index["runs"].append({"sweep": r["sweep"], "run_dir": r["run_dir"], "path": path, "inputs": inputs,
                              "code_hash": str(r.get("code_hash", ""))})
    if len({r["path"] for r in index["runs"]}) != len(index["runs"]):
        problems.append(f"{INDEX}: a run is listed twice")
    return index, problems


def _parquet(path: Path, limits: Limits, max_rows: int):
    """A small parquet file as a DataFrame, its size checked before it is read (Unsafe if too big)."""
    import pandas as pd
    import pyarrow.parquet as pq

    meta = pq.read_metadata(path)
    if meta.num_rows > max_rows or meta.num_columns > 10_000:
        raise Unsafe(f"{meta.num_rows} rows, {meta.num_columns} columns: more than the verifier reads")
    size = sum(meta.row_group(i).total_byte_size for i in range(meta.num_row_groups))
    if size > limits.max_text:
        raise Unsafe(f"{size / 2**20:.0f} MiB unpacked: more than the verifier reads")
    return pd.read_parquet(path)


def check_summaries(root: Path, index: dict, limits: Limits = Limits()) -> list[tuple[str, str]]:
    """Each sweep's metrics.parquet against its runs' metrics.json: (sweep, problem)."""
    import pandas as pd

    out = []
    for s in index["sweeps"]:
        try:
            df = _parquet(inside(root, f"{s['path']}/{SUMMARY}", "file"), limits, limits.max_entries)
        except Exception as exc:  # noqa: BLE001 - unreadable, too large, a link, ...
            out.append((s["name"], f"{SUMMARY} unreadable: {type(exc).__name__}: {shown(exc, 100)}"))
            continue
        if "run_dir" not in df.columns:
            out.append((s["name"], f"{SUMMARY} has no run_dir column"))
            continue
        runs = {r["run_dir"] for r in index["runs"] if r["sweep"] == s["name"]}
        rows = set(df["run_dir"].astype(str))
        if rows != runs:
            out.append((s["name"], f"{SUMMARY} rows ({len(rows)}) are not the archived runs ({len(runs)})"))
        for _, row in df[df["run_dir"].astype(str).isin(runs)].iterrows():
            rd = str(row["run_dir"])
            try:
                rec, _ = load_json(inside(root, f"{s['path']}/{rd}/{METRICS}", "file"), limits.max_text)
            except Unsafe:
                continue
            if not isinstance(rec, dict):
                continue
            for k, v in rec.items():
                if k not in df.columns or k == "error":
                    continue
                cell = row[k]
                cell = None if cell is pd.NA else (cell.item() if hasattr(cell, "item") else cell)
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    try:
                        same = cell is not None and same_number(float(v), float(cell), True, 0, 0)
                    except (TypeError, ValueError):
                        same = False
                else:
                    same = str(cell) == str(v)
                if not same:
                    out.append((s["name"], f"{shown(rd, 60)}: {shown(k, 40)} is {shown(repr(cell), 40)} in {SUMMARY}, "
                                           f"{shown(repr(v), 40)} in {METRICS}"))
    return out


def archived_code_hash(root: Path, limits: Limits) -> tuple[str | None, str]:
    """The code hash of the archived source ``code/src/wmr_exp/`` computed here, or (None, why)."""
    try:
        src_root = inside(root, "code/src/wmr_exp", "dir")
    except Unsafe as exc:
        return None, f"no archived source ({exc})"
    files, odd = _walk_files(src_root)
    if odd:
        name, why = next(iter(odd.items()))
        return None, f"code/src/wmr_exp/{shown(name, 60)}: {why}"
    try:
        src = {f"wmr_exp/{rel}": read_bounded(p, limits.max_text) for rel, p in files.items() if rel.endswith(".py")}
    except Unsafe as exc:
        return None, str(exc)
    return envinfo.snapshot_code_hash(src), ""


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


def _fmt_diff(x: float) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return "0" if x == 0 else f"{x:.2g}"


def table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    line = lambda r: "  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return "\n".join([line(header), line(["-" * w for w in widths]), *(line(r) for r in rows)])


def tolerances(rtol: float | None = None, atol: float | None = None) -> dict:
    """The verifier's tolerances (:data:`.guard.TOLERANCES`), with ``rtol``/``atol`` for every kind."""
    return {kind: {"rtol": t["rtol"] if rtol is None else rtol, "atol": t["atol"] if atol is None else atol}
            for kind, t in TOLERANCES.items()}


# ---------------------------------------------------------------- verify

def verify(path, sample: int | None = None, seed: int = 0, jobs: int | None = None, exact: bool = False,
           rtol: float | None = None, atol: float | None = None, keep: Path | None = None,
           limits: Limits | None = None, trust_code: bool = False, out=None, err=None) -> int:
    """Verify an archive (ZIP or unpacked folder). Prints the report; returns 0 if all matched,
    1 on any mismatch or refusal, 2 for no such file, 128 + the signal when interrupted.
    ``trust_code``: re-run runs whose loops come from outside wmr_exp, importing the archived
    ``code/loops/`` (code from the archive: only for an archive you trust)."""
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


def _verify(path, work, sample, seed, jobs, exact, tol, limits, keep, trust_code, out, err, t0) -> int:
    say = lambda msg: print(msg, file=err, flush=True)  # noqa: E731
    failures: list[str] = []
    container: list[str] = []
    unpacked = None
    if path.is_dir():
        root = path.absolute()
        archive_sha = "(a folder)"
    else:
        archive_sha = sha256_file(path)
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
    say("wmr_exp.archive: checking checksums ...")
    bad_files, n_listed = check_files(root, unpacked, limits)
    index, index_problems = read_index(root, limits)
    failures += index_problems
    zip_note = ""
    if not path.is_dir() and not container:
        streams, zip_note = zipio.payload_problems(path, index["zlib"])
        container += streams
    if not index["runs"] and not index["sweeps"] and not index_problems:
        failures.append(f"{INDEX} lists no sweeps and no runs: nothing can be re-run")

    # ------------------------------------------------ header: code and environment
    def archived_json(rel: str) -> dict:
        try:
            doc, _ = load_json(inside(root, rel, "file"), limits.max_text)
        except Unsafe:
            return {}
        return doc if isinstance(doc, dict) else {}

    archived_env = archived_json("environment/environment.json")
    version = archived_json("code/version.json")
    now_env = envinfo.environment()
    now_code = envinfo.code_state()
    now_hash = code_hash()
    snap, snap_why = archived_code_hash(root, limits)
    print(f"archive: {shown(path, 200)}  (sha256 {archive_sha}; {n_listed} files; created {index['created']}; "
          f"options {', '.join(f'{k}={v}' for k, v in sorted(index['options'].items())) or '-'})", file=out)
    print(f"code:    archived commit {shown(version.get('git_commit', '?'), 40)[:12]}"
          f"{' (dirty)' if version.get('git_dirty') is True else ''}, now {now_code['git_commit'][:12]}"
          f"{' (dirty)' if now_code['git_dirty'] else ''}", file=out)
    if snap is None:
        print(f"         archived source: {snap_why}: the code of the runs cannot be established", file=out)
        failures.append(f"code/src: {snap_why}")
    else:
        print(f"         archived source code/src/ hashes to {snap[:16]} here "
              f"({'the same as this checkout' if snap == now_hash else f'this checkout: {now_hash[:16]}'})",
              file=out)
        claimed = version.get("snapshot_code_hash")
        if claimed is not None and claimed != snap:
            failures.append(f"code/version.json: states the source's code hash {shown(claimed, 80)[:16]}, "
                            f"it hashes to {snap[:16]}")
            print(f"    FAIL {failures[-1]}", file=out)
    diffs = envinfo.differences(archived_env, now_env) if archived_env else [("environment.json", "missing", "")]
    numeric = {k.removeprefix("packages.") for k in envinfo.NUMERIC_KEYS}
    if diffs:
        print("environment differences (archived -> now):", file=out)
        for k, a, b in diffs[:40]:
            tag = "  [numeric: tolerances apply]" if k.removeprefix("packages.") in numeric else ""
            print(f"    {shown(k, 40)}: {shown(a, 60)} -> {shown(b, 60)}{tag}", file=out)
        if len(diffs) > 40:
            print(f"    ... and {len(diffs) - 40} more", file=out)
    else:
        print("environment: the same as when packed", file=out)
    try:
        frozen = read_bounded(inside(root, "environment/pip-freeze.txt", "file"), limits.max_text).decode(errors="replace")
    except Unsafe:
        frozen = None
    if frozen is not None:
        then = set(frozen.splitlines())
        now = set(envinfo.pip_freeze().splitlines())
        changed = sorted({line.split("==")[0].split(" @ ")[0] for line in then ^ now if line and not line.startswith("#")})
        if changed:
            print(f"    pip freeze differs in {len(changed)} packages: {', '.join(shown(c, 30) for c in changed[:12])}"
                  f"{' ...' if len(changed) > 12 else ''}", file=out)
    print(f"tolerances (the verifier's own; --rtol/--atol): series float32 rtol {tol['series_float32']['rtol']:g} "
          f"atol {tol['series_float32']['atol']:g}, float64 rtol {tol['series_float64']['rtol']:g} atol "
          f"{tol['series_float64']['atol']:g}; metrics rtol {tol['metrics']['rtol']:g} atol "
          f"{tol['metrics']['atol']:g}", file=out)
    if index.get("tolerances") not in (None, TOLERANCES):
        print("    note: archive.json states other tolerances: ignored (an archive does not choose how it is checked)",
              file=out)

    # ------------------------------------------------ files and summaries
    print("", file=out)
    if container:
        print("ZIP container:", file=out)
        for c in container:
            print(f"    FAIL {shown(c, 200)}", file=out)
        failures += [f"ZIP container: {c}" for c in container]
    else:
        print("ZIP container: canonical" if not path.is_dir() else "ZIP container: n/a (a folder)", file=out)
    if zip_note:
        print(f"    note: {zip_note}", file=out)
    if bad_files:
        print(f"checksums: {len(bad_files)} of {n_listed} files FAIL:", file=out)
        for name, why in sorted(bad_files.items())[:200]:
            print(f"    FAIL {shown(name, 120)}: {shown(why, 160)}", file=out)
        if len(bad_files) > 200:
            print(f"    ... and {len(bad_files) - 200} more", file=out)
        failures += [f"file {name}: {why}" for name, why in bad_files.items()]
    else:
        print(f"checksums: all {n_listed} files match MANIFEST.sha256", file=out)
    for problem in index_problems:
        print(f"    FAIL {shown(problem, 200)}", file=out)
    summaries = check_summaries(root, index, limits)
    for sweep, problem in summaries[:100]:
        print(f"    FAIL sweep {shown(sweep, 60)}: {problem}", file=out)
    failures += [f"sweep {sweep}: {problem}" for sweep, problem in summaries]
    if index["sweeps"] and not summaries:
        print(f"summaries: every sweep's {SUMMARY} agrees with its runs' {METRICS}", file=out)

    # ------------------------------------------------ re-runs
    runs = index["runs"]
    found = set()
    try:
        files, _ = _walk_files(inside(root, "sweeps", "dir"))
        found = {f"sweeps/{rel.rsplit('/', 1)[0]}" for rel in files
                 if rel.endswith("/" + METRICS) and HYDRA_DIR not in rel.split("/")}
    except Unsafe:
        pass
    for extra in sorted(found - {r["path"] for r in runs})[:100]:
        failures.append(f"run {extra}: present but not in {INDEX}")
        print(f"    FAIL run {shown(extra, 120)}: present but not in {INDEX}", file=out)
    chosen = list(range(len(runs)))
    if sample is not None and sample < len(runs):
        chosen = sorted(random.Random(seed).sample(chosen, sample))
    out_root = Path(keep) if keep is not None else work / "rerun"
    tasks = []
    for i in chosen:
        run = runs[i]
        try:
            prov, _ = load_json(inside(root, f"{run['path']}/{PROVENANCE}", "file"), limits.max_text)
        except Unsafe:
            prov = None
        prov = prov if isinstance(prov, dict) else {}
        mode = run_mode(prov, archived_env, now_env, snap != now_hash)
        tasks.append({"root": str(root), "run": run, "out": str(out_root),
                      "exact": exact or not mode, "tolerances": tol, "mode": mode,
                      "run_code_hash": snap or "", "claimed_code_hash": str(prov.get("code_hash", run["code_hash"])),
                      "trust_code": trust_code, "conf_dir": "code/src/conf", "limits": asdict(limits),
                      "bad": sorted(f for f in bad_files if f.startswith(run["path"] + "/"))})
    print("", file=out)
    what = f"{len(tasks)} of {len(runs)} runs (sample, seed {seed})" if len(tasks) < len(runs) else f"all {len(runs)} runs"
    say(f"wmr_exp.archive: re-running {what} ...")
    rows = _run_all(tasks, jobs, say)
    table_rows, notes = [], []
    for task, row in zip(tasks, rows):
        run = task["run"]
        files_bad = task["bad"]
        mode = ("exact" if not task["mode"] or exact else "tol: " + ",".join(task["mode"]))
        table_rows.append([shown(run["path"].removeprefix("sweeps/"), 100), "FAIL" if files_bad else "ok",
                           shown(row["status"], 30), row["config"], row["metrics"], row["series"],
                           _fmt_diff(row["max_diff"]) + (f" ({shown(row['column'], 20)})"
                                                         if row.get("column") and row["max_diff"] else ""),
                           mode])
        problems = ([f"file {f}: {bad_files[f]}" for f in files_bad] + row["problems"]
                    + ([row["error"]] if row.get("error") else []))
        if problems:
            notes.append((run["path"], problems))
            failures.append(f"run {run['path']}")
    print(table(table_rows, ["run", "files", "status", "config", "metrics", "series", "max|diff|", "mode"]), file=out)
    print("\ncomparison: 'exact' rows must be identical (np.array_equal, NaN==NaN; metrics ==); 'tol' rows "
          "(code or numeric environment differs, named) within the verifier's tolerances above", file=out)
    for run_path, problems in notes[:200]:
        print(f"\n{shown(run_path, 120)}:", file=out)
        for p in problems[:20]:
            print(f"    {shown(p, 300)}", file=out)
    dt = time.perf_counter() - t0
    if failures:
        n_runs_bad = sum(1 for f in failures if f.startswith("run "))
        print(f"\nverify: FAILED ({len(bad_files)} files, {n_runs_bad} of {len(tasks)} re-runs, "
              f"{len(container)} container, {len(summaries)} summary, {len(index_problems)} index and "
              f"{sum(f.startswith('code') for f in failures)} code problems) in {dt:.1f} s", file=out)
        return 1
    print(f"\nverify: OK ({n_listed} files match; {len(tasks)} of {len(runs)} runs re-run and matched) "
          f"in {dt:.1f} s", file=out)
    return 0


def _crashed(task: dict, exc: BaseException) -> dict:
    return {"path": task["run"]["path"], "status": "?", "config": "?", "metrics": "FAIL", "series": "FAIL",
            "max_diff": math.nan, "column": "", "problems": [f"re-run crashed: {type(exc).__name__}: {shown(exc, 120)}"],
            "error": ""}


def _run_all(tasks: list[dict], jobs: int | None, say) -> list[dict]:
    if not tasks:
        return []
    jobs = jobs or min(os.cpu_count() or 1, len(tasks))
    if jobs <= 1 or len(tasks) < 16:
        rows = []
        for k, t in enumerate(tasks, 1):
            rows.append(rerun_one(t))
            say(f"  [{k}/{len(tasks)}] {shown(t['run']['path'], 100)}: {_brief(rows[-1])}")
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
                rows[i] = _crashed(tasks[i], exc)
            say(f"  [{k}/{len(tasks)}] {shown(tasks[i]['run']['path'], 100)}: {_brief(rows[i])}")
    except BaseException:  # interrupted: the workers go now, not when they finish
        for proc in list(getattr(ex, "_processes", {}).values()):
            proc.kill()
        ex.shutdown(wait=False, cancel_futures=True)
        raise
    ex.shutdown()
    return rows  # type: ignore[return-value]


def _brief(row: dict) -> str:
    return "ok" if not row["problems"] and not row.get("error") else "MISMATCH"
