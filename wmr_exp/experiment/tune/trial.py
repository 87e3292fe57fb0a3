"""One Optuna trial: the training runs of one set of gains, each its own run folder.

The study's sweeper (hydra_plugins/wmr_exp_tuner) launches a trial as one job (folder ``trial_<n>``) with the
sampled gains as overrides. Inside that job every training scenario x seed runs as an
ordinary run folder below the trial's folder (``<scenario>,seed=<s>/``), reused when a
finished run with the same identity is there: re-running a study with the same sampler seed
proposes the same gains and so resumes where it stopped. The trial's record (gains,
objective, its terms, the runs) is ``trial.json``; its objective is the job's return value.
"""

from __future__ import annotations

import math
import time
import traceback
from pathlib import Path

from ..compose import compose_plain
from ..config import ConfigError
from ..identity import run_id
from ..io.run_files import finished_record, write_json
from ..runner import execute, failed_record, metrics_record, write_failed, write_run
from ..sweep.plan import job_config_overrides
from .objective import trial_summary
from .protocol import RESERVED, SWEEPER, tune_config
from .space import check_inside, search_space, value_at
from ...names import TRIAL


def train_overrides(job: list[str], extra: list[str], seed: int) -> list[str]:
    """A training run's overrides: the job's (without hydra.* and the reserved keys), the
    scenario's, its seed, and the study's sweeper (whose keys conf/tune/protocol.yaml sets)."""
    keep = [o for o in job_config_overrides(job) if o.lstrip("+~").partition("=")[0] not in RESERVED]
    return [*keep, *extra, f"seed={seed}", SWEEPER]


def run_one(run_dir: Path, overrides: list[str], force: bool) -> tuple[dict, bool]:
    """Run (or reuse) one training run folder; return its metrics record and whether reused."""
    t0 = time.perf_counter()
    try:
        cfg = compose_plain(overrides)
    except ConfigError as exc:
        return failed_record({}, str(exc), 0.0), False
    rid = run_id(cfg)
    rec = None if force else finished_record(run_dir)
    if rec is not None and rec.get("run_id") == rid:
        return rec, True
    try:
        run_cfg, sim = execute(cfg)
        wall = time.perf_counter() - t0
        write_run(run_dir, cfg, run_cfg, sim, overrides, wall, rid)
        return {**metrics_record(run_cfg, sim, wall), "run_id": rid}, False
    except Exception as exc:  # noqa: BLE001 - a failed run is penalised, the study goes on
        msg = f"{type(exc).__name__}: {exc}"
        write_failed(run_dir, cfg, overrides, msg, traceback.format_exc(), time.perf_counter() - t0, rid)
        return failed_record(cfg, msg, time.perf_counter() - t0), False


def run_trial(trial_dir: Path, job: list[str], cfg: dict, number: int | None = None) -> tuple[float, dict]:
    """Run a trial's training runs below ``trial_dir``; return (objective, trial record)."""
    tc = tune_config(cfg)
    space = search_space(cfg)
    check_inside(cfg, space)
    force = bool((cfg.get("cache") or {}).get("force", False))
    runs, reused = [], 0
    for name, extra, seed in tc.train_runs:
        rec, was_reused = run_one(Path(trial_dir) / name, train_overrides(job, extra, seed), force)
        reused += was_reused
        runs.append({"run": name, **{k: rec.get(k) for k in ("status", "error", "run_id", *tc.objective.terms)}})
    summary = trial_summary(runs, tc.objective)
    record = {"trial": number, "controller": (cfg.get("controller") or {}).get("name"),
              "params": {k: value_at(cfg, k) for k in space}, **summary,
              "reused": reused, "runs": runs}
    write_json(Path(trial_dir) / TRIAL, record)
    value = summary["objective"]
    return (value if math.isfinite(value) else tc.objective.penalty), record
