"""A synthetic large sweep for the report's speed benchmark (``benchmarks/bench.py``).

``synthetic_sweep(sweep_dir, n)`` makes a sibling folder with ``n`` rows: the real sweep's
rows repeated under new seeds (metrics jittered by a seeded ±5 %, so the statistics have
something to do), each row's run folder a copy of the real run it repeats made of hard links
(no bytes copied; a symlink would be refused by the report's readers, which follow none, and
each run would be an unreadable one). Scenarios and controllers stay those of the real sweep,
so the per-run figures read real series. The verdicts' extra runs (``.verdicts/``) are linked
the same way, not run again: the copy of ``multirun.yaml`` asks for none
(``report.verdict_runs: false``).
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from ..core.metrics import METRIC_NAMES
from ..names import MULTIRUN, SUMMARY
from .verdict_runs import FOLDER


def synthetic_sweep(sweep_dir, n: int = 1000, out: Path | None = None) -> Path:
    src = Path(sweep_dir)
    df = pd.read_parquet(src / SUMMARY)
    out = Path(out) if out is not None else src.parent / f"{src.name}-x{n}"
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    if (src / MULTIRUN).exists():
        cfg = yaml.safe_load((src / MULTIRUN).read_text()) or {}
        cfg["report"] = {**(cfg.get("report") if isinstance(cfg.get("report"), dict) else {}), "verdict_runs": False}
        (out / MULTIRUN).write_text(yaml.safe_dump(cfg, sort_keys=False))
    if (src / FOLDER).is_dir():
        _linked_copy(src / FOLDER, out / FOLDER)
    base_seeds = sorted(int(s) for s in df["seed"].dropna().unique()) or [0]
    groups = math.ceil(n / len(df))
    rng = np.random.default_rng(0)
    parts = []
    for k in range(groups):
        d = df.copy()
        d["seed"] = pd.array(d["seed"].fillna(0).astype(int) + k * (max(base_seeds) + 1), dtype="Int64")
        d["run_dir"] = [f"{rd},rep={k}" for rd in df["run_dir"]]
        if k:
            for m in METRIC_NAMES:
                d[m] = d[m] * (1 + 0.05 * rng.standard_normal(len(d)))
        parts.append(d)
    big = pd.concat(parts, ignore_index=True).head(n)
    for rd, orig in zip(big["run_dir"], pd.concat([df["run_dir"]] * groups, ignore_index=True).head(n)):
        _linked_copy(src / orig, out / rd)
    big = big.sort_values("run_dir", kind="stable").reset_index(drop=True)
    big.to_parquet(out / SUMMARY, index=False)
    return out


def _linked_copy(src: Path, dst: Path) -> None:
    """``src``'s tree at ``dst``, its files hard links (copies across file systems)."""
    def link(a, b):
        try:
            os.link(a, b)
        except OSError:
            shutil.copy2(a, b)

    shutil.copytree(src, dst, copy_function=link, symlinks=True)
