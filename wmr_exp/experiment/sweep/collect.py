"""``python -m wmr_exp.experiment.sweep.collect DIR``: (re)build a sweep's ``metrics.parquet`` from its run folders.

One row a run: its ``metrics.json`` record, its overrides (``.hydra/overrides.yaml``) as
columns and its folder. Incremental: a row comes from the sweep journal when the job ran in
this multirun, else from the last ``metrics.parquet`` when the run's ``metrics.json`` is
older than it, else from the run folder; only the folders are listed. Works for every
launcher and for sweeps that were interrupted; ``--full`` reads every folder.
"""

from __future__ import annotations

import argparse
import os
import math
import sys
from pathlib import Path

import pandas as pd
from pyarrow import ArrowException as ArrowError

from ...core.metrics import METRIC_NAMES
from ...core.status import INFO_KEYS, STATUSES
from ...names import HYDRA_DIR, METRICS, SUMMARY, is_non_run_key
from ...untrusted import Unsafe, load_json_bounded, load_yaml_bounded, read_parquet_bounded, read_run_file
from ..config import shorten
from ..io.run_files import atomic_target
from . import journal

LEAD = ("run_dir", "run_id", "status", "error", "controller_name", "seed", "wall_time")
_TEXT = ("error", "run_id", "controller_name")


def override_columns_of(overrides) -> dict:
    """Hydra override lines as columns (``+``/``~`` prefixes dropped; values as strings;
    the keys that do not change a run left out)."""
    cols = {}
    for item in overrides or []:
        key, _, value = str(item).partition("=")
        if is_non_run_key(key):
            continue
        cols[key.lstrip("+~")] = value
    return cols


MAX_RECORD = 16 * 2**20  # bytes of a run's metrics.json or overrides.yaml read


def _warn(message: str) -> None:
    print(f"wmr_exp: warning: {message}", file=sys.stderr)


def read_run(sweep_dir: Path, rel: str, warn=_warn) -> tuple[dict, list]:
    """A run folder's metrics record and override lines, read bounded (regular files inside the
    sweep folder, size, depth and aliases capped: :mod:`wmr_exp.untrusted`); an unreadable
    record is named through ``warn`` and counts as failed."""
    try:
        rec = load_json_bounded(read_run_file(sweep_dir, rel, METRICS, MAX_RECORD), METRICS)
        if not isinstance(rec, dict):
            raise Unsafe("not a JSON object")
    except Unsafe as exc:
        rec = {"status": "failed", "error": f"unreadable metrics.json: {exc}"}
        warn(f"{rel}/{METRICS}: unreadable ({shorten(exc, 80)}): recorded as failed")
    try:
        overrides = load_yaml_bounded(read_run_file(sweep_dir, rel, f"{HYDRA_DIR}/overrides.yaml", MAX_RECORD),
                                      "overrides.yaml") or []
    except Unsafe:
        overrides = []
    return rec, [str(o) for o in overrides] if isinstance(overrides, list) else []


def run_folders(sweep_dir: Path) -> dict[str, int]:
    """Run folders below ``sweep_dir`` (those holding a ``metrics.json``; not descended
    into): relative POSIX path -> modification time (ns) of their ``metrics.json``."""
    sweep_dir = Path(sweep_dir)
    found, todo = {}, [sweep_dir]
    while todo:
        folder = todo.pop()
        try:
            entries = list(os.scandir(folder))
        except OSError:
            continue
        for e in entries:
            if e.name.startswith(".") or not e.is_dir(follow_symlinks=False):
                continue
            try:
                found[Path(e.path).relative_to(sweep_dir).as_posix()] = os.stat(os.path.join(e.path, METRICS)).st_mtime_ns
            except OSError:
                todo.append(Path(e.path))  # not a run (yet): a level of nested names, or unfinished
    return found


def frame(items: list[tuple[dict, dict, str]], warn=_warn) -> pd.DataFrame:
    """``(metrics record, override columns, run folder)`` items as metrics.parquet's table:
    run_dir, the override columns (in order of first appearance), the other lead columns,
    the metrics, then any other field (e.g. ``drawn_*``) sorted; sorted by run_dir."""
    rows, override_keys = [], []
    for rec, ov, rd in items:
        for k in ov:
            if k not in override_keys:
                override_keys.append(k)
        rows.append({**rec, **ov, "run_dir": rd})
    columns = [*LEAD[:1], *override_keys, *(c for c in LEAD[1:] if c not in override_keys), *METRIC_NAMES]
    df = pd.DataFrame(rows)
    for c in columns:
        if c not in df:
            df[c] = pd.NA if c in override_keys or c in _TEXT else float("nan")
    extra = [c for c in df.columns if c not in columns]
    df = df[columns + sorted(extra)]
    for c in [*METRIC_NAMES, "wall_time", *(c for c in df.columns if c.startswith("drawn_"))]:
        numbers = pd.to_numeric(df[c], errors="coerce").astype("float64")
        wrong = numbers.isna() & df[c].notna() & ~df[c].map(lambda v: isinstance(v, float) and math.isnan(v))
        for i in df.index[wrong][:5]:  # reported, not silently missing
            warn(f"{df.at[i, 'run_dir']}/{METRICS}: {c} = {shorten(repr(df.at[i, c]), 40)} is not a number "
                 "(recorded as missing)")
        df[c] = numbers
    for c, dtype in INFO_KEYS.items():
        if c in df:
            df[c] = df[c].astype(dtype) if dtype == "boolean" else pd.to_numeric(df[c], errors="coerce")
    for c in dict.fromkeys(["error", "run_id", "controller_name", "status", *override_keys]):
        if c != "seed":
            df[c] = df[c].astype("string")
    seeds = pd.to_numeric(df["seed"], errors="coerce")
    try:
        df["seed"] = seeds.astype("Int64")
    except (TypeError, ValueError, OverflowError):  # a seed beyond int64 (validation now refuses them)
        df["seed"] = pd.array([int(v) if isinstance(v, (int, float)) and abs(v) < 2**63 and v == v else pd.NA
                               for v in seeds], dtype="Int64")
    return df.sort_values("run_dir", kind="stable").reset_index(drop=True)


def collect(sweep_dir: Path, write: bool = True, full: bool = False, warn=_warn) -> pd.DataFrame:
    """One row per run: overrides, metrics, status, error, wall time, run folder.

    A run's row comes from the journal while its ``metrics.json`` is the one the journal
    line was made from (same modification time), else from its folder; ``full`` reads every
    folder. With ``write``, metrics.parquet is replaced when its content changed and the
    journal is compacted. A record that cannot be read, or a metric that is not a number, is
    named through ``warn``."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"{sweep_dir}: no such sweep folder")
    folders = run_folders(sweep_dir)
    known, consumed = ({}, []) if full else journal.runs(sweep_dir)
    items, entries = [], []
    for rd in sorted(folders):
        mtime = folders[rd]
        hit = next((e for e in reversed(known.get(rd, ())) if e.get("mtime_ns") == mtime), None)
        rec, overrides = (hit["rec"], hit["overrides"]) if hit else read_run(sweep_dir, rd, warn)
        items.append((rec, override_columns_of(overrides), rd))
        entries.append({"run": rd, "status": rec.get("status", "failed"), "rec": rec,
                        "overrides": overrides, "mtime_ns": mtime})
    df = frame(items, warn)
    if write:
        if not _same_as_on_disk(df, sweep_dir / SUMMARY):
            with atomic_target(sweep_dir / SUMMARY) as tmp:
                df.to_parquet(tmp, index=False)
        journal.compact(sweep_dir, entries, consumed)
    return df


def _same_as_on_disk(df: pd.DataFrame, path: Path) -> bool:
    """True when ``path`` already holds exactly ``df`` (then it is left untouched); read bounded
    (a file that is damaged or too big to be this table is simply replaced)."""
    try:
        old = read_parquet_bounded(path, SUMMARY, max_rows=len(df), pandas=True)
        pd.testing.assert_frame_equal(old, df)
        return True
    except (OSError, ValueError, AssertionError, ArrowError):  # Unsafe is a ValueError
        return False


def summary_line(df: pd.DataFrame, name: str = "sweep") -> str:
    counts = df["status"].value_counts()
    shown = [s for s in STATUSES if s != "lost" or counts.get(s, 0)]  # lost only when there are some
    return f"{name}: {len(df)} runs: " + ", ".join(f"{int(counts.get(s, 0))} {s}" for s in shown)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m wmr_exp.experiment.sweep.collect", description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir", type=Path)
    ap.add_argument("--full", action="store_true", help="read every run folder, not the journal")
    args = ap.parse_args(argv)
    try:
        df = collect(args.sweep_dir, full=args.full)
    except FileNotFoundError as exc:
        print(f"wmr_exp.experiment.sweep.collect: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a full disk, a read-only folder: nothing half-written is left
        print(f"wmr_exp.experiment.sweep.collect: cannot write in {args.sweep_dir} "
              f"({exc.strerror or exc}); no file is left half-written", file=sys.stderr)
        return 1
    print(summary_line(df, str(args.sweep_dir)))
    print(f"wrote {args.sweep_dir / SUMMARY}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
