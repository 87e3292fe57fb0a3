"""One job of ``python -m wmr_exp``, from its resolved config: every launcher runs this.

Hydra's launchers reach it through the CLI's task function (:func:`wmr_exp.cli.task`), the
wmr_exp launchers call :func:`sweep_job` directly with the plain config they composed. A job
never raises: whatever goes wrong inside it (a failing simulation, a full disk, a folder that
cannot be written, an interpolation that cannot be resolved) becomes that run's ``failed``
record, or one line when not even that can be written, and the sweep goes on.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from ...names import FAILED, HYDRA_DIR, METRICS
from ..identity import run_id
from ..io.run_files import atomic_write_bytes, finished_record, is_disk_full, run_lock
from ..runner import execute, write_failed, write_run
from . import journal

REASON_CHARS = 300  # a failure's reason as printed


def one_line(text, limit: int = REASON_CHARS) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


@dataclass
class Outcome:
    """What one job did: its status, whether an earlier run was reused, the failure's reason,
    whether the run's record is on disk, and that record (metrics.json's content)."""

    status: str
    reused: bool = False
    error: str = ""
    recorded: bool = True
    record: dict | None = None


def _record_failure(out_dir: Path, data: dict, overrides: list[str], error: str, trace: str, wall: float,
                    rid: str) -> Outcome:
    try:
        rec = write_failed(out_dir, data, overrides, error, trace, wall, rid)
        return Outcome(FAILED, error=error, record=rec)
    except Exception as exc:  # noqa: BLE001 - not even the failure can be written: say so, go on
        why = "nothing can be written there" if is_disk_full(exc) else "its record cannot be written"
        print(f"wmr_exp: {out_dir}: failed ({one_line(error, 160)}); {why} "
              f"({type(exc).__name__}: {one_line(exc, 120)}); a re-run will redo it", file=sys.stderr, flush=True)
        return Outcome(FAILED, error=error, recorded=False)


def _write_hydra_files(out_dir: Path, files: dict[str, bytes]) -> None:
    folder = out_dir / HYDRA_DIR
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        atomic_write_bytes(folder / name, data)


def run_job(cfg: dict, out_dir: Path, overrides: list[str], reuse: bool, hydra_files: dict[str, bytes] | None = None,
            error: str = "", trace: str = "") -> Outcome:
    """Simulate one job and write its run folder under the folder's lock; never raises an
    Exception (a failure is the run's ``failed`` record).

    ``cfg`` is the resolved config; with ``error`` (it could not be composed or resolved) it
    is what there is of it, and the run is recorded as failed with that message. With
    ``reuse``, a finished run with the same identity (config and code hash) is reused unless
    ``cache.force=true``. ``hydra_files`` (``.hydra/``'s files, by name) are written first."""
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    try:
        with run_lock(out_dir):
            return _run_locked(cfg, out_dir, overrides, reuse, hydra_files or {}, error, trace, t0)
    except OSError as exc:  # the lock file cannot be made: the folder cannot be written
        return _record_failure(out_dir, cfg, overrides, error or f"{type(exc).__name__}: {exc}",
                               trace or traceback.format_exc(), time.perf_counter() - t0, "")


def _run_locked(cfg: dict, out_dir: Path, overrides: list[str], reuse: bool, hydra_files: dict, error: str,
                trace: str, t0: float) -> Outcome:
    rid = "" if error else run_id(cfg)
    if not error and reuse and not (cfg.get("cache") or {}).get("force", False):
        rec = finished_record(out_dir)
        if rec is not None and rec.get("run_id") == rid:
            return Outcome(rec["status"], reused=True, record=rec)
    try:
        _write_hydra_files(out_dir, hydra_files)
        if error:
            return _record_failure(out_dir, cfg, overrides, error, trace, time.perf_counter() - t0, rid)
        run_cfg, sim = execute(cfg)
        rec = write_run(out_dir, cfg, run_cfg, sim, overrides, time.perf_counter() - t0, rid)
        return Outcome(sim.status, record=rec)
    except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
        return _record_failure(out_dir, cfg, overrides, f"{type(exc).__name__}: {exc}",
                               traceback.format_exc(), time.perf_counter() - t0, rid)


def sweep_job(cfg: dict | None, out_dir: Path, overrides: list[str], sweep_dir: Path,
              hydra_files: dict[str, bytes] | None = None, error: str = "", trace: str = "") -> dict:
    """One job of a multirun: :func:`run_job` (finished runs reused), then its line in the
    sweep journal (progress, metrics.parquet). Returns ``{"status", "reused"}``.

    The wmr_exp launchers call this as the task function's ``plain_job``."""
    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    outcome = run_job(cfg if cfg is not None else {}, out_dir, overrides, reuse=True, hydra_files=hydra_files,
                      error=error or ("" if cfg is not None else "no config"), trace=trace)
    record_outcome(Path(sweep_dir), out_dir, outcome, overrides, time.perf_counter() - t0)
    return {"status": outcome.status, "reused": outcome.reused}


def record_outcome(sweep_dir: Path, out_dir: Path, outcome: Outcome, overrides: list[str], wall: float) -> None:
    """The job's journal line; a journal that cannot be written is skipped (it is a shortcut:
    the run's files are what count)."""
    try:
        name = Path(os.path.relpath(out_dir.resolve(), sweep_dir.resolve())).as_posix()
        mtime = os.stat(out_dir / METRICS).st_mtime_ns if outcome.recorded else None
        journal.record(sweep_dir, name, outcome.status, wall, outcome.reused,
                       outcome.record if outcome.recorded else None, overrides, mtime, outcome.recorded)
    except OSError:
        pass
