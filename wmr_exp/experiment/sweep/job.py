"""One job of ``python -m wmr_exp``, from its resolved config: every launcher runs this.

Hydra's launchers reach it through the CLI's task function (:func:`wmr_exp.cli.task`), the
wmr_exp launchers call it directly with the plain config they composed.
"""

from __future__ import annotations

import os
import time
import traceback
from pathlib import Path

import yaml

from ...names import HYDRA_DIR, METRICS
from ..identity import run_id
from ..io.run_files import atomic_write_bytes, finished_record
from ..runner import execute, write_failed, write_run
from . import journal


def _finished(out_dir: Path, rid: str) -> dict | None:
    """The record of a complete earlier run with the same identity, else None."""
    rec = finished_record(out_dir)
    return rec if rec and rec.get("run_id") == rid else None


def run_job(cfg: dict | None, out_dir: Path, overrides: list[str], sweep_dir: Path | None = None,
            error: str = "") -> dict:
    """Simulate and write the run folder ``out_dir``; never raise for a failed run.

    In a multirun (``sweep_dir`` given) a finished run with the same identity (config and
    code hash) is reused unless ``cache.force=true``, and the outcome goes to the sweep
    journal (progress, metrics.parquet). ``error`` (with ``cfg`` None): the job's config
    could not be composed; it is recorded as a failed run with that message. Returns
    ``{"status", "reused"}``.
    """
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    rec, reused = None, False
    if cfg is None:
        hydra_dir = out_dir / HYDRA_DIR
        hydra_dir.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(hydra_dir / "overrides.yaml", yaml.safe_dump(list(overrides)).encode())
        rec = write_failed(out_dir, {}, overrides, error or "no config", error, 0.0)
    else:
        rid = run_id(cfg)
        if sweep_dir is not None and not cfg.get("cache", {}).get("force", False):
            rec = _finished(out_dir, rid)
        reused = rec is not None
        if rec is None:
            try:
                run_cfg, sim = execute(cfg)
                rec = write_run(out_dir, cfg, run_cfg, sim, overrides, time.perf_counter() - t0, rid)
            except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
                rec = write_failed(out_dir, cfg, overrides, f"{type(exc).__name__}: {exc}", traceback.format_exc(),
                                   time.perf_counter() - t0, rid)
    if sweep_dir is not None:
        sweep_dir = Path(sweep_dir)
        try:
            name = Path(os.path.relpath(out_dir.resolve(), sweep_dir.resolve())).as_posix()
            mtime = os.stat(out_dir / METRICS).st_mtime_ns
            journal.record(sweep_dir, name, rec["status"], time.perf_counter() - t0, reused, rec, overrides, mtime)
        except OSError:
            pass  # the journal is a shortcut; the run's files are what count
    return {"status": rec["status"], "reused": reused}
