"""``python -m wmr_exp [overrides]``: one run, or a multirun (``-m`` or ``+sweep=NAME``).

Every job's config is validated before Hydra starts, so a user's mistake stops the
command at once with one line naming the key, the value and what is allowed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf

from .experiment.compose import CONF_DIR, compose_plain, to_plain
from .experiment.config import ConfigError
from .experiment.identity import run_id
from .experiment.io.run_files import finished_record
from .names import METRICS, SUMMARY
from .experiment.sweep.job import run_job
from .callback import finish, sweep_settings
from .experiment.sweep.plan import (Parsed, check_jobs, hydra_overrides_of, job_config_overrides, plan_jobs,
                                   validation_jobs)

HYDRA_INFO_FLAGS = ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--version",
                    "--shell-completion", "-sc", "--resolve", "-p", "--package")


def _overrides(argv: list[str]) -> list[str]:
    return [a for a in argv if not a.startswith("-") and "=" in a]


def prevalidate(argv: list[str]) -> tuple[int, tuple | None]:
    """Validate every job of this command; print the first error and return (2, None),
    else (0, (jobs, composed hydra config))."""
    overrides = _overrides(argv)
    try:
        all_jobs, hcfg = plan_jobs(overrides)
        hydra_lines = hydra_overrides_of(overrides, hcfg, "-m" in argv or "--multirun" in argv)
        check_jobs(validation_jobs(all_jobs), hydra_lines)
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
    parse = Parsed()
    if any(run_id(compose_plain(job_config_overrides(job), parse)) not in done for job in jobs):
        return None
    name, report = sweep_settings(hcfg, sweep_dir)
    print(f"[{name}] all {len(jobs)} runs finished earlier with the same config and code: reused "
          f"(cache.force=true redoes them)", file=sys.stderr)
    return finish(sweep_dir, name, report, reused=len(jobs))


def _job(cfg: DictConfig) -> dict:
    """One Hydra job: simulate and write the run folder (:func:`~wmr_exp.experiment.sweep.job.run_job`)."""
    hc = HydraConfig.get()
    sweep_dir = Path(hc.sweep.dir) if hc.mode == RunMode.MULTIRUN else None
    overrides = OmegaConf.to_container(hc.overrides.task)  # as written, not resolved (as overrides.yaml)
    return run_job(to_plain(cfg), Path(hc.runtime.output_dir), overrides, sweep_dir)


# the wmr_exp launchers (hydra_plugins/wmr_exp_launcher) call this with the plain config they
# composed, instead of building a DictConfig and Hydra's job context for every run
_job.plain_job = run_job
task = hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")(_job)


def main(argv: list[str] | None = None) -> int:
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
    try:
        task()
    except ValueError as exc:
        if not str(exc).startswith("Only one of"):  # Hydra's check of its command-line flags
            raise
        print(f"wmr_exp: {exc}", file=sys.stderr)
        return 2
    return 0
