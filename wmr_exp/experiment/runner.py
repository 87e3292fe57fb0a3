"""Running one run and writing its folder (SPEC §7).

:func:`run` is the Python entry point (compose, validate, simulate, optionally write);
:func:`execute` validates and simulates a composed config; :func:`write_run` and
:func:`write_failed` write a run folder atomically, ``metrics.json`` last, so that a folder
with a ``metrics.json`` is complete. The CLI and the sweep launchers call these per job.
"""

from __future__ import annotations

import functools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import yaml
from omegaconf import DictConfig, OmegaConf

from .compose import compose_plain
from .config import RunConfig, loop_compile_error, validate
from ..core.metrics import METRIC_NAMES
from ..core.engine_build import LoopCompileError
from ..core.simulate import SimResult, simulate
from .identity import external_loop_provenance, run_code_hash, run_id
from ..core.status import FAILED
from ..names import CONFIG, ERROR, HYDRA_DIR, LAYOUT, MCAP, METRICS, PROVENANCE, TIMESERIES
from .io.run_files import (atomic_write_bytes, json_bytes, write_checksums,
                           write_json, write_timeseries)
from .provenance import provenance

_YAML_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


@dataclass
class RunResult:
    """One run: ``timeseries`` (DataFrame, SPEC §7 columns), ``metrics`` (dict), ``config``."""

    timeseries: pd.DataFrame
    metrics: dict
    config_dict: dict
    status: str
    run_config: RunConfig
    sim: SimResult

    @property
    def config(self) -> DictConfig:
        """The resolved config as an OmegaConf DictConfig."""
        return OmegaConf.create(self.config_dict)


def execute(cfg: dict) -> tuple[RunConfig, SimResult]:
    """Validate then simulate a composed config (plain dict); ConfigError for any mistake,
    a loop Numba cannot compile included."""
    run_cfg, traj = validate(cfg)
    try:
        return run_cfg, simulate(run_cfg, traj)
    except LoopCompileError as exc:
        raise loop_compile_error(exc) from None


def metrics_record(run_cfg: RunConfig, sim: SimResult, wall_time: float, error: str = "") -> dict:
    rec = {**sim.metrics, "status": sim.status, "controller_name": run_cfg.controller.name,
           "seed": run_cfg.seed, "wall_time": wall_time, "error": error, **sim.info}
    rec.update({f"drawn_{k}": v for k, v in sim.drawn.items()})
    return rec


def write_run(out_dir: Path, cfg: dict, run_cfg: RunConfig, sim: SimResult,
              overrides: list[str], wall_time: float, rid: str | None = None) -> dict:
    """Write a run's folder: .hydra/ (if absent), timeseries.parquet, run.mcap, provenance.json,
    and metrics.json last: its presence marks the run complete. Returns metrics.json's record."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg_yaml = yaml.dump(cfg, Dumper=_YAML_DUMPER, sort_keys=False)  # safe_dump's output, C emitter
    hydra_dir = out_dir / HYDRA_DIR
    if not (hydra_dir / "config.yaml").exists():  # outside Hydra (wmr_exp.run): the same layout
        hydra_dir.mkdir(exist_ok=True)
        atomic_write_bytes(hydra_dir / "config.yaml", cfg_yaml.encode())
        atomic_write_bytes(hydra_dir / "overrides.yaml", yaml.safe_dump(list(overrides)).encode())
    rid = rid or run_id(cfg)
    atomic_write_bytes(out_dir / CONFIG, cfg_yaml.encode())
    prov = {**provenance(run_cfg.seed, list(overrides)), "run_id": rid, "code_hash": run_code_hash(cfg)}
    prov.update(external_loop_provenance(cfg))
    write_timeseries(out_dir / TIMESERIES, sim.series, run_cfg.output.series_dtype, sim.loops)
    if run_cfg.output.mcap:
        from .io.mcap_writer import write_run_mcap

        write_run_mcap(out_dir / MCAP, sim.series,
                       config_yaml=cfg_yaml, provenance=prov,
                       log_rate_hz=run_cfg.output.log_rate_hz, loops=sim.loops)
        atomic_write_bytes(out_dir / LAYOUT, _layout_bytes(json_bytes(sim.loops)))
    write_json(out_dir / PROVENANCE, prov)
    write_checksums(out_dir, (TIMESERIES, MCAP, LAYOUT, PROVENANCE, CONFIG))  # checked when the run is reused
    rec = {**metrics_record(run_cfg, sim, wall_time), "run_id": rid}
    write_json(out_dir / METRICS, rec)
    return rec


@functools.lru_cache(maxsize=8)
def _layout_bytes(loops_json: bytes) -> bytes:
    from .io.foxglove_layout import foxglove_layout
    from .io.plain_topics import loop_topics

    return json_bytes(foxglove_layout(loop_topics(json.loads(loops_json))))


def failed_record(cfg: dict, error: str, wall_time: float) -> dict:
    """The metrics record of a run that raised: NaN metrics, ``failed`` and the message."""
    cfg = cfg if isinstance(cfg, dict) else {}
    ctrl = cfg.get("controller") if isinstance(cfg.get("controller"), dict) else {}
    seed = cfg.get("seed", 0)
    rec = {name: math.nan for name in METRIC_NAMES}
    rec.update(status=FAILED, error=error, controller_name=str(ctrl.get("name", "")),
               seed=seed if isinstance(seed, int) and not isinstance(seed, bool) else 0, wall_time=wall_time)
    return rec


def write_failed(out_dir: Path, cfg: dict, overrides: list[str], error: str, trace: str,
                 wall_time: float, rid: str = "") -> dict:
    """Record a run that raised: its metrics.json says ``failed`` and keeps the message
    (``error.txt`` the traceback); returns the record. Raises OSError when even that cannot
    be written."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        atomic_write_bytes(out_dir / ERROR, trace.encode())
    except OSError:
        pass  # the traceback is a convenience; metrics.json is the record
    rec = {**failed_record(cfg, error, wall_time), "run_id": rid}
    write_json(out_dir / METRICS, rec)
    return rec


def run(overrides=(), output_dir: str | None = None) -> RunResult:
    """Run one simulation from Hydra overrides, e.g. ``run(["controller=no_adapt"])``.

    Parameters
    ----------
    overrides : sequence of str
        Hydra overrides on ``conf/config.yaml``.
    output_dir : str, optional
        If given, the run's files (SPEC §7) are written there; otherwise nothing is written.

    Returns
    -------
    RunResult
        ``.timeseries`` (pandas DataFrame, one row per control sample), ``.metrics``, ``.config``.
    """
    t0 = time.perf_counter()
    overrides = list(overrides)
    cfg = compose_plain(overrides)
    run_cfg, sim = execute(cfg)
    wall = time.perf_counter() - t0
    if output_dir is not None:
        write_run(Path(output_dir), cfg, run_cfg, sim, overrides, wall)
    ts = pd.DataFrame(sim.series, copy=False)
    return RunResult(ts, dict(sim.metrics), cfg, sim.status, run_cfg, sim)
