"""``python -m wmr_exp [overrides]``: one run, or a multirun (``-m`` or ``+sweep=NAME``).

Every job's config is validated before Hydra starts, so a user's mistake stops the
command at once with one line naming the key, the value and what is allowed.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from .experiment.runner import execute, write_failed, write_run
from .experiment.compose import CONF_DIR, compose_plain, to_plain
from .experiment.config import ConfigError, compile_check, validate
from .experiment.identity import run_id
from .experiment.io.run_files import finished_record
from .names import METRICS, SUMMARY, is_non_run_key
from .experiment.sweep import progress
from .callback import finish, sweep_settings
from .experiment.sweep.plan import job_config_overrides, plan_jobs, sweep_params, validation_jobs

PREVALIDATED = False  # True while Hydra runs a command whose jobs prevalidate() checked

HYDRA_INFO_FLAGS = ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--version",
                    "--shell-completion", "-sc", "--resolve", "-p", "--package")


def _overrides(argv: list[str]) -> list[str]:
    return [a for a in argv if not a.startswith("-") and "=" in a]


def prevalidate(argv: list[str]) -> tuple[int, tuple | None]:
    """Validate every job of this command and compile (or load) the engine of each pair of
    loops it uses, so the workers load it from the disk cache and a loop Numba cannot compile
    stops here; print the first error and return (2, None), else (0, (jobs, composed hydra
    config))."""
    overrides = _overrides(argv)
    try:
        all_jobs, hcfg = plan_jobs(overrides)
        jobs = validation_jobs(sweep_params(hcfg), overrides)
        seen = set()
        for job in jobs:
            job_values = tuple(o for o in job if not is_non_run_key(o.partition("=")[0]))
            if job_values in seen:
                continue
            seen.add(job_values)
            run_cfg, _ = validate(compose_plain(job_config_overrides(job)))
            compile_check(run_cfg)
    except ConfigError as exc:
        print(f"wmr_exp: {exc}", file=sys.stderr)
        return 2, None
    return 0, (all_jobs, hcfg)


def reuse_finished_sweep(jobs: list[list[str]], hcfg) -> int | None:
    """When every job of a multirun already finished with the same identity, skip Hydra's
    launch (which composes each job twice) and only aggregate; return the exit status.
    Return None when something is left to run."""
    sweep_dir = Path(str(hcfg.hydra.sweep.dir))
    if hcfg.get("cache", {}).get("force", False) or not (sweep_dir / SUMMARY).is_file():
        return None
    records = (finished_record(p.parent) for p in sweep_dir.rglob(METRICS))
    done = {rec.get("run_id") for rec in records if rec}
    if len(done) < len(jobs):
        return None
    if any(run_id(compose_plain(job_config_overrides(job))) not in done for job in jobs):
        return None
    name, report = sweep_settings(hcfg, sweep_dir)
    print(f"[{name}] all {len(jobs)} runs finished earlier with the same config and code: reused "
          f"(cache.force=true redoes them)", file=sys.stderr)
    return finish(sweep_dir, name, report, reused=len(jobs))


def _finished(out_dir: Path, rid: str) -> str | None:
    """Status of a complete earlier run with the same identity, else None."""
    rec = finished_record(out_dir)
    return rec["status"] if rec and rec.get("run_id") == rid else None


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def task(cfg: DictConfig) -> dict:
    """One Hydra job: simulate and write the run folder; never raise for a failed run.

    In a multirun a finished run with the same identity (config and code hash) is reused
    unless ``cache.force=true``.
    """
    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    overrides = list(hc.overrides.task)
    multirun = hc.mode == RunMode.MULTIRUN
    data = to_plain(cfg)
    rid = run_id(data)
    t0 = time.perf_counter()
    status = None
    if multirun and not data.get("cache", {}).get("force", False):
        status = _finished(out_dir, rid)
    reused = status is not None
    if not reused:
        try:
            run_cfg, sim = execute(data)
            write_run(out_dir, data, run_cfg, sim, overrides, time.perf_counter() - t0, rid)
            status = sim.status
        except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
            write_failed(out_dir, data, overrides, f"{type(exc).__name__}: {exc}", traceback.format_exc(),
                         time.perf_counter() - t0, rid)
            status = "failed"
    if multirun:
        sweep_dir = Path(hc.sweep.dir).resolve()
        name = os.path.relpath(out_dir.resolve(), sweep_dir)
        try:
            progress.record(sweep_dir, name, status, time.perf_counter() - t0, reused)
        except OSError:
            pass  # progress is a convenience; the run's files are what count
    return {"status": status, "reused": reused}


def main(argv: list[str] | None = None) -> int:
    global PREVALIDATED
    argv = sys.argv[1:] if argv is None else argv
    checked = not any(a.split("=")[0] in HYDRA_INFO_FLAGS for a in argv)
    if checked:
        code, plan = prevalidate(argv)
        if code:
            return code
        jobs, hcfg = plan
        if "-m" in argv or "--multirun" in argv or hcfg.hydra.mode == RunMode.MULTIRUN:
            code = reuse_finished_sweep(jobs, hcfg)
            if code is not None:
                return code
    sys.argv = [sys.argv[0], *argv]
    PREVALIDATED = checked  # the sweeper (hydra_plugins.wmr_exp_sweeper) then skips its own check
    try:
        task()
    except ValueError as exc:
        if not str(exc).startswith("Only one of"):  # Hydra's check of its command-line flags
            raise
        print(f"wmr_exp: {exc}", file=sys.stderr)
        return 2
    finally:
        PREVALIDATED = False
    return 0
