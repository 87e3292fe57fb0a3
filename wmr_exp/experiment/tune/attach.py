"""A sweep that ran tuned presets keeps their records: ``<sweep>/tuning/NAME.{yaml,json,trials.parquet}``.

So the sweep folder alone holds what its report shows (the protocol, default and tuned
gains, each study's trials for the Pareto fronts), whatever happens to ``outputs/tuned``.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd

from ...names import TUNED_DIR, TUNING_DIR
from .preset import HISTORY, RECORD

PREFIX = "tuned/"  # controller=tuned/NAME


def tuned_presets(df: pd.DataFrame) -> list[str]:
    """The NAMEs of the tuned presets a sweep's metrics table ran (controller=tuned/NAME)."""
    if "controller" not in df:
        return []
    values = df["controller"].dropna().astype(str)
    return sorted({v[len(PREFIX):] for v in values if v.startswith(PREFIX)})


def attach_tuning(sweep_dir: Path, df: pd.DataFrame, tuned_dir: Path | str = TUNED_DIR) -> list[str]:
    """Copy the records of the tuned presets in ``df`` into ``sweep_dir/tuning``; return their names."""
    names = tuned_presets(df)
    if not names:
        return []
    dest = Path(sweep_dir) / TUNING_DIR
    dest.mkdir(exist_ok=True)
    done = []
    for name in names:
        files = [Path(tuned_dir) / f"{name}{ext}" for ext in (".yaml", RECORD, HISTORY)]
        if all(f.is_file() for f in files):
            for f in files:
                shutil.copy2(f, dest / f.name)
            done.append(name)
    return done
