"""``python -m wmr_exp [overrides]``: one run, or a multirun (``-m`` or ``+sweep=NAME``).

Every job's config is validated before Hydra starts, so a user's mistake stops the
command at once with one line naming the key, the value and what is allowed.
"""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from .app import CONF_DIR, compose_plain, execute, to_plain, write_failed, write_run
from .config import ConfigError, validate
from .sweep_plan import plan_jobs

HYDRA_INFO_FLAGS = ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--version",
                    "--shell-completion", "-sc", "--resolve", "-p", "--package")


def _overrides(argv: list[str]) -> list[str]:
    return [a for a in argv if not a.startswith("-") and "=" in a]


def prevalidate(argv: list[str]) -> int:
    """Validate every job of this command; print the first error and return 2, else 0."""
    overrides = _overrides(argv)
    try:
        jobs, _ = plan_jobs(overrides)
        seen = set()
        for job in jobs:
            job_values = tuple(o for o in job if not o.startswith(("hydra", "+sweep", "sweep")))
            if job_values in seen:
                continue
            seen.add(job_values)
            validate(compose_plain([o for o in job if not o.startswith("hydra")]))
    except ConfigError as exc:
        print(f"wmr_exp: {exc}", file=sys.stderr)
        return 2
    return 0


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def task(cfg: DictConfig) -> dict:
    """One Hydra job: simulate and write the run folder; never raise for a failed run."""
    hc = HydraConfig.get()
    out_dir = Path(hc.runtime.output_dir)
    overrides = list(hc.overrides.task)
    data = to_plain(cfg)
    t0 = time.perf_counter()
    try:
        run_cfg, sim = execute(data)
    except Exception as exc:  # noqa: BLE001 - a failed run is recorded, the sweep goes on
        write_failed(out_dir, data, overrides, f"{type(exc).__name__}: {exc}", traceback.format_exc(),
                     time.perf_counter() - t0)
        return {"status": "failed"}
    write_run(out_dir, data, run_cfg, sim, overrides, time.perf_counter() - t0)
    return {"status": sim.status}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not any(a.split("=")[0] in HYDRA_INFO_FLAGS for a in argv):
        code = prevalidate(argv)
        if code:
            return code
    sys.argv = [sys.argv[0], *argv]
    task()
    return 0
