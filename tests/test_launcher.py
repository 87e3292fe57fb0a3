"""The wmr_exp launcher's way of running a job against Hydra's own.

For every job of every shipped sweep file: the grid is the basic sweeper's, and the plain
config, the run folder and the three ``.hydra`` files the launcher makes are exactly what
Hydra's ``load_sweep_config`` + ``run_job`` give. Then the cases where the launcher must hand a
job to Hydra, and a multirun through the launcher compared file by file with Hydra's basic
launcher.
"""

from __future__ import annotations

import logging
import os
import pickle

import pandas as pd
import pytest
import yaml
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra._internal.hydra import Hydra
from hydra._internal.utils import create_config_search_path
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.types import HydraContext, RunMode
from omegaconf import OmegaConf, open_dict

from sweep_util import cli, metrics_files
from wmr_exp.experiment.compose import CONF_DIR, Parser
from wmr_exp.experiment.job import Task
from wmr_exp.experiment.launch import Launch, PlainJob
from wmr_exp.experiment.sweep.plan import expand, sweep_params

SWEEPS = sorted(p.stem for p in (CONF_DIR / "sweep").glob("*.yaml"))


class Multirun:
    """The master config and config loader of ``python -m wmr_exp ARGS``, made as Hydra's
    ``_run_hydra`` makes them (the mode, then the composition for a multirun)."""

    def __init__(self, overrides: list[str], task=None):
        root = logging.getLogger()
        self._logging = (root.handlers[:], root.level)
        GlobalHydra.instance().clear()
        self.hydra = Hydra.create_main_hydra2(task_name="wmr_exp",
                                              config_search_path=create_config_search_path(str(CONF_DIR)))
        overrides = list(overrides)
        if self.hydra.get_mode(config_name="config", overrides=overrides) is None:
            overrides.append("hydra.mode=MULTIRUN")
        self.config = self.hydra.compose_config("config", overrides, run_mode=RunMode.MULTIRUN)
        str(self.config.hydra.sweep.dir)  # resolved (and cached) before any job, as Hydra's sweepers do
        self.loader = self.hydra.config_loader
        self.launch = Launch(HydraContext(config_loader=self.loader, callbacks=None), task or Task(), self.config)

    def close(self):
        """Clear Hydra's state, and put back this process's logging: preparing a job sets up its job
        logging, a file handler in a job folder no test makes, to which a later test's log line
        (e.g. the launcher's, when a worker dies) would otherwise go and fail."""
        GlobalHydra.instance().clear()
        root = logging.getLogger()
        handlers, level = self._logging
        for handler in root.handlers[:]:
            if handler not in handlers:
                root.removeHandler(handler)
                handler.close()
        for handler in handlers:
            if handler not in root.handlers:
                root.addHandler(handler)
        root.setLevel(level)

    def jobs(self) -> list[list[str]]:
        args = list(self.config.hydra.overrides.task)
        return expand(sweep_params(self.config), args, Parser(self.loader))

    def prepared(self, idx: int, job: list[str]) -> PlainJob | None:
        return self.launch.prepare(self.launch.base(self.launch.composer.choices(self.launch.parse(job))), idx, job)

    def hydra_job(self, idx: int, job: list[str]) -> dict:
        """What Hydra's launcher + run_job give for this job (joblib's job id)."""
        cfg = self.loader.load_sweep_config(self.config, list(job))
        with open_dict(cfg):
            cfg.hydra.job.id = f"{cfg.hydra.job.name}_{idx}"
            cfg.hydra.job.num = idx
        out = os.path.join(str(cfg.hydra.sweep.dir), str(cfg.hydra.sweep.subdir))
        with open_dict(cfg.hydra.runtime):
            cfg.hydra.runtime.output_dir = os.path.abspath(out)
        task = OmegaConf.masked_copy(cfg, [k for k in cfg.keys() if k != "hydra"])
        return {"cfg": OmegaConf.to_container(task, resolve=True), "out_dir": out,
                "files": {"config.yaml": OmegaConf.to_yaml(task).encode(),
                          "hydra.yaml": OmegaConf.to_yaml(OmegaConf.masked_copy(cfg, "hydra")).encode(),
                          "overrides.yaml": OmegaConf.to_yaml(cfg.hydra.overrides.task).encode()}}


@pytest.fixture
def multirun():
    made = []

    def make(overrides):
        made.append(Multirun(overrides))
        return made[-1]

    yield make
    for m in made:
        m.close()


ADHOC = ["controller=paper,no_adapt", "disturbance=step,random", "seed=0,1", "plant.m=4.5"]  # no sweep folder set


EVERY_JOB = 8  # a sweep file with more jobs is checked on a sample (Hydra composes each in ~0.1 s);
# WMR_EXP_EVERY_JOB=100000 checks every job of every sweep file (minutes)


def sample(m: Multirun, jobs: list[list[str]]) -> list[int]:
    """Every job's index up to EVERY_JOB jobs; beyond, the first job of each combination of group
    choices (a seeded sample of EVERY_JOB combinations where there are more), the last job of
    the grid and a seeded sample of the rest, EVERY_JOB in all at least."""
    import os
    import random

    every = int(os.environ.get("WMR_EXP_EVERY_JOB", EVERY_JOB))
    if len(jobs) <= every:
        return list(range(len(jobs)))
    first: dict = {}
    for i, job in enumerate(jobs):
        first.setdefault(m.launch.composer.choices(m.launch.parse(job)), []).append(i)
    combos = list(first.values())
    combos = random.Random(1).sample(combos, every) if len(combos) > every else combos
    picked = {idx[0] for idx in combos} | {len(jobs) - 1}
    rest = sorted(set(range(len(jobs))) - picked)
    picked |= set(random.Random(0).sample(rest, min(len(rest), max(0, every - len(picked)))))
    return sorted(picked)


@pytest.mark.parametrize("name", [*SWEEPS, "ad hoc"])
def test_every_job_of_every_sweep_file_is_composed_as_hydra_composes_it(name, multirun):
    m = multirun(ADHOC if name == "ad hoc" else [f"+sweep={name}"])
    jobs = m.jobs()
    # the grid is Hydra's basic sweeper's, job for job and in order
    params = [f"{k}={v}" for k, v in sweep_params(m.config).items()] + list(m.config.hydra.overrides.task)
    hydra_grid = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(params), None)[0]
    assert jobs == hydra_grid and len(jobs) > 1
    for idx in sample(m, jobs):
        job = jobs[idx]
        mine = m.prepared(idx, job)
        assert mine is not None and not mine.error, job  # the plain way applies to every shipped job
        want = m.hydra_job(idx, job)
        assert mine.cfg == want["cfg"], job
        assert str(mine.out_dir) == want["out_dir"], job
        assert mine.hydra_files == want["files"], job


def test_group_choices_are_the_overrides_hydra_composes_with(multirun):
    m = multirun(["controller=paper"])
    found, todo = set(), [""]  # every config group, as Hydra's list_groups gives them
    while todo:
        parent = todo.pop()
        for name in m.loader.list_groups(parent):
            path = f"{parent}/{name}" if parent else name
            if path not in found:
                found.add(path)
                todo.append(path)
    assert {"controller/inner", "controller/outer", "sweep", "hydra/launcher", "hydra/sweeper"} <= found
    lines = ["controller=paper", "controller/inner=ideal", "+sweep=paper", "hydra.sweep.dir=x", "seed=1",
             "controller.inner.beta1=2", "controller.outer={k1: 2}", "disturbance=[step,random]", "~cache"]
    parsed = OverridesParser.create().parse_overrides(lines)
    # Hydra's rule (defaults_list.Overrides): a group of the loader, a hydra.* line or a @package
    hydra_rule = [o.input_line for o in parsed if o.is_hydra_override() or o.package is not None
                  or (o.key_or_group in found and not isinstance(o.value(), dict))]
    assert m.launch.composer.choices(parsed) == tuple(hydra_rule) == (
        "controller=paper", "controller/inner=ideal", "+sweep=paper", "hydra.sweep.dir=x", "disturbance=[step,random]")


@pytest.mark.parametrize("job, why", [
    (["controller=paper", "controller.inner={beta1: 2.0}"], "a dict value: Hydra merges it"),
    (["controller=paper", "+extra='${hydra:job.name}'"], "an interpolation reading Hydra's state"),
    (["controller=paper", "+when='${now:%H}'"], "a resolver with a clock"),
    (["controller=paper", "+sweep=paper", "sweep.name=other"], "the sweep folder reads sweep.name"),
])
def test_jobs_the_shortcut_cannot_copy_go_to_hydra(job, why, multirun, tmp_path):
    m = multirun(["controller=paper", f"hydra.sweep.dir={tmp_path}/${{sweep.name}}"])
    assert m.prepared(0, job) is None, why


def test_a_mistake_in_one_job_is_a_failed_run_not_a_lost_sweep(tmp_path):
    # sim.nope is not a key: prevalidation would stop the command, so call the sweep from
    # Hydra's side the way a job that slipped through meets it
    m = Multirun(["seed=0", f"hydra.sweep.dir={tmp_path}"])
    try:
        out = m.launch.run_batch((), [(0, ["seed=0", "sim.nope=1"]), (1, ["seed=1", "sim.duration=0.2"])])
    finally:
        m.close()
    assert [o.status.name for o in out] == ["COMPLETED", "COMPLETED"]
    bad = pd.read_json(tmp_path / "seed=0,sim.nope=1" / "metrics.json", typ="series")
    assert bad["status"] == "failed" and "sim.nope" in bad["error"] and "unknown key" in bad["error"]
    assert yaml.safe_load((tmp_path / "seed=1,sim.duration=0.2" / "metrics.json").read_text())["status"] == "ok"


@pytest.mark.slow
def test_a_multirun_through_the_launcher_writes_what_hydras_basic_launcher_writes(tmp_path):
    args = ["-m", "controller=paper,kanayama_only", "disturbance=none,step", "seed=0", "sim.duration=0.5",
            "sweep.report=false", "plant={m: 4.5}"]  # a dict value: these jobs go to Hydra in both
    for launcher in ("basic", "wmr_exp"):
        cli(*args, f"hydra.sweep.dir={tmp_path / launcher}", f"hydra/launcher={launcher}", check=True)
    a, b = tmp_path / "basic", tmp_path / "wmr_exp"
    assert sorted(metrics_files(a)) == sorted(metrics_files(b)) and len(metrics_files(a)) == 4
    for run in metrics_files(a):
        files = {p.relative_to(a / run).as_posix() for p in (a / run).rglob("*")}
        assert files == {p.relative_to(b / run).as_posix() for p in (b / run).rglob("*")}
        for name in (".hydra/config.yaml", ".hydra/overrides.yaml", "config.yaml"):
            assert (a / run / name).read_bytes() == (b / run / name).read_bytes(), name
        ha, hb = (yaml.safe_load((d / run / ".hydra/hydra.yaml").read_text())["hydra"] for d in (a, b))
        for h in (ha, hb):
            for key in ("id", "num"):
                h["job"].pop(key)
            h["runtime"]["output_dir"] = os.path.relpath(h["runtime"]["output_dir"], tmp_path).split(os.sep, 1)[1]
            h["overrides"]["hydra"] = [o for o in h["overrides"]["hydra"] if "sweep.dir" not in o and "launcher" not in o]
            h["sweep"].pop("dir")
            h.pop("launcher")
            h["runtime"]["choices"].pop("hydra/launcher")
        assert ha == hb, run
        ta, tb = (pd.read_parquet(d / run / "timeseries.parquet") for d in (a, b))
        pd.testing.assert_frame_equal(ta, tb)
    ma, mb = (pd.read_parquet(d / "metrics.parquet").drop(columns=["wall_time"]) for d in (a, b))
    pd.testing.assert_frame_equal(ma, mb)


class CrashingTask:
    """A plain task that takes its worker process down for seed=2 (a segfault, the OOM killer)."""

    def __call__(self, cfg):
        raise AssertionError("the launcher calls run_plain")

    def run_plain(self, job: PlainJob):
        job.out_dir.mkdir(parents=True, exist_ok=True)
        if job.error:
            (job.out_dir / "failed.txt").write_text(job.error)
            return {"status": "failed"}
        if "seed=2" in job.overrides:
            os.kill(os.getpid(), 9)
        with open(job.out_dir / "ran.txt", "a") as fh:
            fh.write("x")
        return {"status": "ok"}


def test_a_worker_that_dies_loses_no_other_job(tmp_path):
    import multiprocessing

    from hydra_plugins.wmr_exp_launcher.launcher import WmrExpLauncher, _in_order

    m = Multirun(["seed=0", f"hydra.sweep.dir={tmp_path}"], task=CrashingTask())
    try:
        jobs = [[f"seed={i}"] for i in range(6)]
        batches = m.launch.batches(jobs, 0, 3, 2)
        assert [len(b) for _, b in batches] == [3, 3]
        done = WmrExpLauncher(n_jobs=2).pool(m.launch, batches, 2, multiprocessing.get_context("fork"))
    finally:
        m.close()
    rets = _in_order(done, [(i, j) for i, j in enumerate(jobs)])
    assert [r.overrides for r in rets] == jobs  # one answer a job, in order
    assert [r.return_value["status"] for r in rets] == ["ok", "ok", "failed", "ok", "ok", "ok"]
    assert "worker process running this job died" in (tmp_path / "seed=2" / "failed.txt").read_text()
    for i in (0, 1, 3, 4, 5):  # run again at most twice after a crash took its batch's answers
        assert 1 <= len((tmp_path / f"seed={i}" / "ran.txt").read_text()) <= 3


def test_a_launch_sent_to_a_worker_that_did_not_fork_runs_its_jobs_as_here(multirun, tmp_path):
    """A Dask worker gets the launch pickled, Hydra's singletons (config store, ...) with it,
    and composes its batches itself: the same config and files as in this process."""
    cloudpickle = pytest.importorskip("cloudpickle", reason="Dask's serialiser: pip install 'wmr_exp[dask]'")
    m = multirun(["controller=paper", "disturbance=none,step", "seed=0,1", f"hydra.sweep.dir={tmp_path}"])
    sent = pickle.loads(cloudpickle.dumps(m.launch))  # as Dask sends it (OmegaConf's resolvers are closures)
    for idx, job in enumerate(m.jobs()):
        here = m.prepared(idx, job)
        there = sent.prepare(sent.base(sent.composer.choices(sent.parse(job))), idx, job)
        assert (there.cfg, there.out_dir, there.hydra_files) == (here.cfg, here.out_dir, here.hydra_files)
