"""One job of a sweep, or a single run: simulate and write its folder, and never raise.

:func:`run_job` is what the Hydra task (``wmr_exp.cli.task``) does for each job, under the run
folder's lock (:func:`.io.run_files.run_lock`): reuse a finished run with the same identity,
else write Hydra's ``.hydra/`` record (``hydra.output_subdir`` is null in conf/config.yaml, so
Hydra itself writes nothing into a run folder), simulate and write the run. Whatever goes wrong
(a failing simulation, a full disk, a folder that cannot be written, an interpolation that does
not resolve) becomes the run's ``failed`` record, or one line on stderr when not even that can
be written; the :class:`Outcome` says which. It takes the resolved config as a plain dict:
the CLI's task resolves Hydra's DictConfig (:func:`plain_config`), the wmr_exp launchers
compose it themselves and call :meth:`Task.run_plain`, which adds the job's line to the sweep
journal (progress, metrics.parquet).
"""

from __future__ import annotations

import math
import os
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from ..core.status import FAILED
from ..names import ERROR, HYDRA_DIR, METRICS
from .compose import to_plain
from .identity import run_id
from .io.run_files import atomic_write_bytes, finished_record, is_disk_full, run_lock
from .launch import PlainJob
from .resolvers import as_lines
from .runner import execute, write_failed, write_run
from .sweep import journal
from .values import interpolation_reason

# the metrics a single run's line shows: the first three of these that it has
HEADLINE = ("iae_pos_post", "peak_err_post", "chatter_rms", "iae_pos", "ss_err_pos", "peak_torque")
REASON_CHARS = 300  # a failure's reason as printed


def finished_run(out_dir: Path, rid: str) -> dict | None:
    """The record of a complete earlier run with the same identity, else None."""
    rec = finished_record(out_dir)
    return rec if rec and rec.get("run_id") == rid else None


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


def _unresolved(cfg: DictConfig) -> dict:
    """The job's config as written, interpolations left as they are (for a failed record)."""
    try:
        data = OmegaConf.to_container(cfg, resolve=False)
        data.pop("hydra", None)
        return data
    except Exception:  # noqa: BLE001
        return {}


def hydra_files(cfg: DictConfig) -> dict[str, bytes]:
    """What Hydra would save in the job's ``.hydra/`` (``hydra.output_subdir`` is null in
    conf/config.yaml: the job writes them, atomically and under the run's lock)."""
    try:
        hc = HydraConfig.instance().cfg
        return {"config.yaml": OmegaConf.to_yaml(cfg).encode(), "hydra.yaml": OmegaConf.to_yaml(hc).encode(),
                "overrides.yaml": OmegaConf.to_yaml(hc.hydra.overrides.task).encode()}
    except Exception:  # noqa: BLE001 - Hydra's own record is a convenience; the run goes on without it
        return {}


def _write_hydra_files(out_dir: Path, files: dict[str, bytes]) -> None:
    folder = out_dir / HYDRA_DIR
    folder.mkdir(parents=True, exist_ok=True)
    for name, data in files.items():
        atomic_write_bytes(folder / name, data)


def plain_config(cfg: DictConfig) -> tuple[dict, str, str]:
    """A Hydra job's config as a plain resolved dict, with ("", "") or, when an interpolation
    does not resolve (e.g. ``${oc.env:UNSET}``), the config as written, the reason and the
    traceback: that run fails, the sweep goes on."""
    try:
        return to_plain(cfg), "", ""
    except Exception as exc:  # noqa: BLE001
        key = getattr(exc, "full_key", "") or "config"
        return (_unresolved(cfg), f"config error: {key}: cannot resolve an interpolation: {interpolation_reason(exc)}",
                traceback.format_exc())


def run_job(cfg: dict, out_dir: Path, overrides: list[str], reuse: bool, hydra_record: dict[str, bytes] | None = None,
            error: str = "", trace: str = "") -> Outcome:
    """Simulate one job and write its run folder under the folder's lock; never raises an
    Exception (a failure is the run's ``failed`` record, see :func:`_record_failure`).

    ``cfg`` is the resolved config; with ``error`` (it could not be composed or resolved) it
    is what there is of it, and the run is recorded as failed with that message.
    ``hydra_record``: the files of ``.hydra/``, by name, written first."""
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    try:
        with run_lock(out_dir):
            return _run_locked(cfg, out_dir, overrides, reuse, hydra_record or {}, error, trace, t0)
    except OSError as exc:  # the lock file cannot be made: the folder cannot be written
        return _record_failure(out_dir, cfg, overrides, error or f"{type(exc).__name__}: {exc}",
                               trace or traceback.format_exc(), time.perf_counter() - t0, "")


def _run_locked(cfg: dict, out_dir: Path, overrides: list[str], reuse: bool, hydra_record: dict, error: str,
                trace: str, t0: float) -> Outcome:
    rid = "" if error else run_id(cfg)
    if not error and reuse and not (cfg.get("cache") or {}).get("force", False):
        rec = finished_run(out_dir, rid)
        if rec is not None:
            return Outcome(rec["status"], reused=True, record=rec)
    try:
        _write_hydra_files(out_dir, hydra_record)
        if error:
            return _record_failure(out_dir, cfg, overrides, error, trace, time.perf_counter() - t0, rid)
        run_cfg, sim = execute(cfg)
        rec = write_run(out_dir, cfg, run_cfg, sim, overrides, time.perf_counter() - t0, rid)
        return Outcome(sim.status, record=rec)
    except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
        return _record_failure(out_dir, cfg, overrides, f"{type(exc).__name__}: {exc}",
                               traceback.format_exc(), time.perf_counter() - t0, rid)


def record_outcome(sweep_dir: Path, out_dir: Path, outcome: Outcome, overrides: list[str], wall: float) -> None:
    """The job's line in the sweep journal; a journal that cannot be written is skipped (it is
    a shortcut: the run's files are what count)."""
    try:
        name = Path(os.path.relpath(out_dir.resolve(), Path(sweep_dir).resolve())).as_posix()
        mtime = os.stat(out_dir / METRICS).st_mtime_ns if outcome.recorded else None
        journal.record(sweep_dir, name, outcome.status, wall, outcome.reused,
                       outcome.record if outcome.recorded else None, overrides, mtime, outcome.recorded)
    except OSError:
        pass


def outcome_line(outcome: Outcome, out_dir: Path, wall: float) -> str:
    """A single run's one line: status, the headline metrics (or why it failed), its folder."""
    if outcome.status == FAILED:
        where = f" -> {out_dir} ({ERROR} has the traceback)" if outcome.recorded else ""
        return f"wmr_exp: failed: {one_line(outcome.error)}{where}"
    rec = outcome.record or {}
    if not rec:
        rec = finished_record(out_dir) or {}
    shown = [k for k in HEADLINE if isinstance(rec.get(k), (int, float)) and math.isfinite(rec[k])][:3]
    metrics = ", ".join(f"{k} {rec[k]:.4g}" for k in shown)
    t_end = next((rec[k] for k in ("t_diverge", "t_diverged") if isinstance(rec.get(k), (int, float))
                  and math.isfinite(rec[k])), None)  # SPEC §6.1 t_diverge (was t_diverged)
    if outcome.status != "ok" and t_end is not None:
        metrics = f"at t = {t_end:.4g} s" + (f"; {metrics}" if metrics else "")
    return f"wmr_exp: {outcome.status} in {wall:.1f} s" + (f": {metrics}" if metrics else "") + f" -> {out_dir}"


class Task:
    """The Hydra task of ``python -m wmr_exp``: Hydra calls it with a job's config (a single
    run, or a job of Hydra's own launchers); wmr_exp's launchers call :meth:`run_plain` with the
    plain config they composed (it is a :class:`.launch.PlainTask`). A job never raises for a
    failed run; in a multirun a finished run with the same identity is reused unless
    ``cache.force=true``, and each job adds its line to the sweep journal."""

    def __call__(self, cfg: DictConfig) -> dict:
        from .lifecycle import die_with_launcher

        die_with_launcher()
        hc = HydraConfig.get()
        out_dir, overrides = Path(hc.runtime.output_dir), as_lines(hc.overrides.task)
        multirun = hc.mode == RunMode.MULTIRUN
        t0 = time.perf_counter()
        sweep_dir = Path(hc.sweep.dir).resolve() if multirun else None
        if sweep_dir is not None and not out_dir.resolve().is_relative_to(sweep_dir):
            print(f"wmr_exp: {one_line(out_dir, 200)}: outside the sweep folder {sweep_dir}: not run",
                  file=sys.stderr, flush=True)
            return {"status": FAILED, "reused": False}
        data, error, trace = plain_config(cfg)
        if multirun and not error and data.get("tune"):
            return _trial(out_dir, overrides, data, sweep_dir)
        outcome = run_job(data, out_dir, overrides, reuse=multirun, hydra_record=hydra_files(cfg),
                          error=error, trace=trace)
        if multirun:
            record_outcome(sweep_dir, out_dir, outcome, overrides, time.perf_counter() - t0)
        else:
            line = outcome_line(outcome, out_dir, time.perf_counter() - t0)
            print(line, file=sys.stderr if outcome.status == FAILED else sys.stdout, flush=True)
            _log_to_file(line)
            if outcome.status == FAILED:
                raise SystemExit(1)
        return {"status": outcome.status, "reused": outcome.reused}

    def run_plain(self, job: PlainJob) -> dict:
        """One job of a multirun from its plain config (``cfg`` None comes with ``error``)."""
        if job.cfg is not None and job.cfg.get("tune"):
            return _trial(job.out_dir, job.overrides, job.cfg, job.sweep_dir)
        t0 = time.perf_counter()
        outcome = run_job(job.cfg if job.cfg is not None else {}, job.out_dir, job.overrides, reuse=True,
                          hydra_record=job.hydra_files,
                          error=job.error or ("" if job.cfg is not None else "no config"))
        record_outcome(job.sweep_dir, job.out_dir, outcome, job.overrides, time.perf_counter() - t0)
        return {"status": outcome.status, "reused": outcome.reused}


def _log_to_file(line: str) -> None:
    """Add ``line`` to the job's log file (Hydra's wmr_exp.log), not to the console again."""
    import contextlib
    import logging

    record = logging.LogRecord(__name__, logging.INFO, __file__, 0, line, None, None)
    for handler in logging.getLogger().handlers:
        if isinstance(handler, logging.FileHandler):
            with contextlib.suppress(Exception):
                handler.handle(record)


def _trial(out_dir: Path, overrides: list[str], data: dict, sweep_dir: Path) -> float:
    """One Optuna trial of a tuning study: its training runs, each its own run folder below
    ``out_dir``; the return value (the objective) goes to the study (hydra_plugins/wmr_exp_tuner)."""
    from .tune.trial import run_trial

    t0 = time.perf_counter()
    value, rec = run_trial(out_dir, overrides, data, data["tune"].get("trial"))
    try:
        journal.record(sweep_dir, f"{out_dir.name}: objective {value:.6g}", rec["status"],
                       time.perf_counter() - t0, rec["reused"] == rec["n_runs"])
    except OSError:
        pass
    return value
