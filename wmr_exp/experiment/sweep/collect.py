"""``python -m wmr_exp.experiment.sweep.collect DIR``: (re)build a sweep's ``metrics.parquet`` from its run folders.

Reads only what the runs wrote (``metrics.json`` and ``.hydra/overrides.yaml``), so it works
for every launcher and for sweeps that were interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import pandas as pd
import yaml
from pyarrow import ArrowException as ArrowError

from ...core.metrics import METRIC_NAMES
from ...core.status import INFO_KEYS, STATUSES
from ...names import HYDRA_DIR, METRICS, SUMMARY, is_non_run_key
from ..io.run_files import run_dirs

LEAD = ("run_dir", "run_id", "status", "error", "controller_name", "seed", "wall_time")


def override_columns(run_dir: Path) -> dict:
    """The run's Hydra overrides as columns (``+``/``~`` prefixes dropped; values as strings)."""
    path = run_dir / HYDRA_DIR / "overrides.yaml"
    cols = {}
    if path.exists():
        for item in yaml.safe_load(path.read_text()) or []:
            key, _, value = str(item).partition("=")
            if is_non_run_key(key):
                continue
            key = key.lstrip("+~")
            cols[key] = value
    return cols


def collect(sweep_dir: Path, write: bool = True) -> pd.DataFrame:
    """One row per run: overrides, metrics, status, error, wall time, run folder."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"{sweep_dir}: no such sweep folder")
    rows, override_keys = [], []
    for rd in run_dirs(sweep_dir):
        try:
            rec = json.loads((rd / METRICS).read_text())
        except (OSError, ValueError) as exc:
            rec = {"status": "failed", "error": f"unreadable metrics.json: {exc}"}
        ov = override_columns(rd)
        for k in ov:
            if k not in override_keys:
                override_keys.append(k)
        rows.append({**rec, **ov, "run_dir": str(rd.relative_to(sweep_dir))})
    columns = [*LEAD[:1], *override_keys, *(c for c in LEAD[1:] if c not in override_keys), *METRIC_NAMES]
    df = pd.DataFrame(rows)
    for c in columns:
        if c not in df:
            df[c] = pd.NA if c in override_keys or c in ("error", "run_id", "controller_name") else float("nan")
    extra = [c for c in df.columns if c not in columns]
    df = df[columns + sorted(extra)]
    for c in [*METRIC_NAMES, "wall_time", *(c for c in df.columns if c.startswith("drawn_"))]:
        df[c] = pd.to_numeric(df[c], errors="coerce").astype("float64")
    for c, dtype in INFO_KEYS.items():
        if c in df:
            df[c] = df[c].astype(dtype) if dtype == "boolean" else pd.to_numeric(df[c], errors="coerce")
    for c in dict.fromkeys(["error", "run_id", "controller_name", "status", *override_keys]):
        if c != "seed":
            df[c] = df[c].astype("string")
    df["seed"] = pd.to_numeric(df["seed"], errors="coerce").astype("Int64")
    df = df.sort_values("run_dir", kind="stable").reset_index(drop=True)
    if write and not _same_as_on_disk(df, sweep_dir / SUMMARY):
        tmp = sweep_dir / (SUMMARY + ".tmp")
        df.to_parquet(tmp, index=False)
        os.replace(tmp, sweep_dir / SUMMARY)
    return df


def _same_as_on_disk(df: pd.DataFrame, path: Path) -> bool:
    """True when ``path`` already holds exactly ``df`` (then it is left untouched)."""
    try:
        pd.testing.assert_frame_equal(pd.read_parquet(path), df)
        return True
    except (OSError, ValueError, AssertionError, ArrowError):
        return False


def summary_line(df: pd.DataFrame, name: str = "sweep") -> str:
    counts = df["status"].value_counts()
    shown = [s for s in STATUSES if s != "lost" or counts.get(s, 0)]  # lost only when there are some
    return f"{name}: {len(df)} runs: " + ", ".join(f"{int(counts.get(s, 0))} {s}" for s in shown)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m wmr_exp.experiment.sweep.collect", description=__doc__.splitlines()[0])
    ap.add_argument("sweep_dir", type=Path)
    args = ap.parse_args(argv)
    try:
        df = collect(args.sweep_dir)
    except FileNotFoundError as exc:
        print(f"wmr_exp.experiment.sweep.collect: {exc}", file=sys.stderr)
        return 2
    print(summary_line(df, str(args.sweep_dir)))
    print(f"wrote {args.sweep_dir / SUMMARY}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
