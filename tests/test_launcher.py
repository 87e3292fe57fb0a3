"""The wmr_exp launcher's composition shortcut against Hydra's own composition.

For every job of every shipped sweep file: the grid is the basic sweeper's, and the plain
config, the run folder and the three ``.hydra`` files the launcher makes are exactly what
Hydra's ``load_sweep_config`` + ``run_job`` give. Then the cases where the launcher must hand a
job to Hydra, and a multirun through the launcher compared file by file with Hydra's basic
launcher.
"""

from __future__ import annotations

import os
from pathlib import Path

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

from hydra_plugins.wmr_exp_launcher import _batching as batching
from sweep_util import cli, metrics_files
from wmr_exp import cli as wmr_cli
from wmr_exp.experiment import compose
from wmr_exp.experiment.compose import CONF_DIR
from wmr_exp.experiment.overrides import is_config_step
from wmr_exp.experiment.sweep.plan import Parsed, expand, sweep_params

SWEEPS = sorted(p.stem for p in (CONF_DIR / "sweep").glob("*.yaml"))


class Multirun:
    """The master config and config loader of ``python -m wmr_exp ARGS``, made as Hydra's
    ``_run_hydra`` makes them (the mode, then the composition for a multirun)."""

    def __init__(self, overrides: list[str]):
        GlobalHydra.instance().clear()
        self.hydra = Hydra.create_main_hydra2(task_name="wmr_exp",
                                              config_search_path=create_config_search_path(str(CONF_DIR)))
        overrides = list(overrides)
        if self.hydra.get_mode(config_name="config", overrides=overrides) is None:
            overrides.append("hydra.mode=MULTIRUN")
        self.config = self.hydra.compose_config("config", overrides, run_mode=RunMode.MULTIRUN)
        str(self.config.hydra.sweep.dir)  # resolved (and cached) before any job, as Hydra's sweepers do
        self.loader = self.hydra.config_loader
        self.spec = batching.make_spec(HydraContext(config_loader=self.loader, callbacks=None), wmr_cli._job,
                                       self.config, forked=True)

    def close(self):
        GlobalHydra.instance().clear()

    def jobs(self) -> list[list[str]]:
        args = list(self.config.hydra.overrides.task)
        return expand(sweep_params(self.config), args, Parsed(OverridesParser.create(config_loader=self.loader)))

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


@pytest.mark.parametrize("name, own_conf", [*((n, True) for n in SWEEPS), ("uncertainty", False), ("paper", False),
                                            ("ad hoc", True), ("ad hoc", False)])
def test_every_job_of_every_sweep_file_is_composed_as_hydra_composes_it(name, own_conf, multirun):
    m = multirun(ADHOC if name == "ad hoc" else [f"+sweep={name}"])
    # own_conf: through wmr_exp's cached compose_step (the app composes from conf/); else
    # through the app's config loader (load_sweep_config), as for any other Hydra app
    assert m.spec.own_conf
    m.spec.own_conf = own_conf
    jobs = m.jobs()
    # the grid is Hydra's basic sweeper's, job for job and in order
    params = [f"{k}={v}" for k, v in sweep_params(m.config).items()] + list(m.config.hydra.overrides.task)
    hydra_grid = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(params), None)[0]
    assert jobs == hydra_grid and len(jobs) > 1
    parse = Parsed()
    bases = {}
    if own_conf:  # as after the up-front check: siblings of a combination are derived from it
        hydra_lines = tuple(OmegaConf.to_container(m.config.hydra.overrides.hydra))
        keys = [hydra_lines + tuple(o.input_line for o in parse(job) if is_config_step(o, m.spec.groups))
                for job in jobs]
        compose.compose_step.cache_clear()
        compose.compose_steps(keys)
        compose.collect_steps()
        # derived siblings in every sweep but those whose group choices are all composed by Hydra
        assert any(k in compose._DERIVED for k in keys) == (
            name not in ("ablation", "timestep", "uncertainty", "deadzone")), name
    for idx, job in enumerate(jobs):
        parsed = parse(job)
        step = tuple(o.input_line for o in parsed if is_config_step(o, m.spec.groups))
        base = bases.setdefault(step, batching.compose_base(m.spec, step))
        mine = batching.prepare(m.spec, base, idx, parsed)
        assert mine is not None and not mine.error, job  # the shortcut applies to every shipped job
        want = m.hydra_job(idx, job)
        assert mine.cfg == want["cfg"], job
        assert mine.out_dir == want["out_dir"], job
        assert mine.files == want["files"], job


def test_the_config_groups_are_what_hydras_list_groups_gives(multirun):
    """all_groups asks the loader's repository directly; the same groups as Hydra's own
    list_groups, recursively (conf/'s, Hydra's and the plugins')."""
    from wmr_exp.experiment.compose import all_groups

    m = multirun(["controller=paper"])
    found, todo = set(), [""]
    while todo:
        parent = todo.pop()
        for name in m.loader.list_groups(parent):
            path = f"{parent}/{name}" if parent else name
            if path not in found:
                found.add(path)
                todo.append(path)
    assert all_groups(m.loader) == frozenset(found) == m.spec.groups
    assert {"controller/inner", "controller/outer", "sweep", "hydra/launcher", "hydra/sweeper"} <= found


def test_config_steps_are_the_overrides_hydra_composes_with(multirun):
    m = multirun(["controller=paper"])
    parsed = OverridesParser.create().parse_overrides(
        ["controller=paper", "controller/inner=ideal", "+sweep=paper", "hydra.sweep.dir=x", "seed=1",
         "controller.inner.beta1=2", "controller.outer={k1: 2}", "disturbance=[step,random]", "~cache"])
    assert [o.input_line for o in parsed if is_config_step(o, m.spec.groups)] == [
        "controller=paper", "controller/inner=ideal", "+sweep=paper", "hydra.sweep.dir=x", "disturbance=[step,random]"]


@pytest.mark.parametrize("job, why", [
    (["controller=paper", "controller.inner={beta1: 2.0}"], "a dict value: Hydra merges it"),
    (["controller=paper", "+extra='${hydra:job.name}'"], "an interpolation reading Hydra's state"),
    (["controller=paper", "+when='${now:%H}'"], "a resolver with a clock"),
    (["controller=paper", "+sweep=paper", "sweep.name=other"], "the sweep folder reads sweep.name"),
])
def test_jobs_the_shortcut_cannot_copy_go_to_hydra(job, why, multirun, tmp_path):
    m = multirun(["controller=paper", f"hydra.sweep.dir={tmp_path}/${{sweep.name}}"])
    parsed = OverridesParser.create().parse_overrides(job)
    step = tuple(o.input_line for o in parsed if is_config_step(o, m.spec.groups))
    assert batching.prepare(m.spec, batching.compose_base(m.spec, step), 0, parsed) is None, why


def test_a_mistake_in_one_job_is_a_failed_run_not_a_lost_sweep(tmp_path):
    # sim.nope is not a key: prevalidation would stop the command, so call the sweep from
    # Hydra's side the way a job that slipped through meets it
    m = Multirun(["seed=0", f"hydra.sweep.dir={tmp_path}"])
    try:
        out = batching.run_batch(m.spec, (), [(0, ["seed=0", "sim.nope=1"]), (1, ["seed=1", "sim.duration=0.2"])])
    finally:
        m.close()
    assert [o.completed for o in out] == [True, True]
    bad = pd.read_json(tmp_path / "seed=0,sim.nope=1" / "metrics.json", typ="series")
    assert bad["status"] == "failed" and "sim.nope" in bad["error"] and "unknown key" in bad["error"]
    assert yaml.safe_load((tmp_path / "seed=1,sim.duration=0.2" / "metrics.json").read_text())["status"] == "ok"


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


def _crashing_plain_job(cfg, out_dir, overrides, sweep_dir, hydra_record=None, error=""):
    """A plain job that takes its worker process down for seed=2 (a segfault, the OOM killer)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if error:
        (out_dir / "failed.txt").write_text(error)
        return {"status": "failed"}
    if "seed=2" in overrides:
        os.kill(os.getpid(), 9)
    with open(out_dir / "ran.txt", "a") as fh:
        fh.write("x")
    return {"status": "ok"}


def _crashing_task(cfg):
    raise AssertionError("the launcher calls plain_job")


_crashing_task.plain_job = _crashing_plain_job


def test_a_worker_that_dies_loses_no_other_job(tmp_path):
    import multiprocessing

    from hydra_plugins.wmr_exp_launcher.launcher import WmrExpLauncher

    m = Multirun(["seed=0", f"hydra.sweep.dir={tmp_path}"])
    try:
        spec = batching.make_spec(HydraContext(config_loader=m.loader, callbacks=None), _crashing_task, m.config,
                                  forked=True)
        jobs = [[f"seed={i}"] for i in range(6)]
        batches = batching.plan_batches(spec, jobs, 0, 3, 2)
        assert [len(b) for _, b in batches] == [3, 3]
        outcomes = WmrExpLauncher(n_jobs=2)._pool(spec, batches, 2, multiprocessing.get_context("fork"))
    finally:
        m.close()
    rets = batching.job_returns(outcomes)
    assert [r.overrides for r in rets] == jobs  # one answer a job, in order
    assert [r.return_value["status"] for r in rets] == ["ok", "ok", "failed", "ok", "ok", "ok"]
    assert "worker process running this job died" in (tmp_path / "seed=2" / "failed.txt").read_text()
    for i in (0, 1, 3, 4, 5):  # run again at most twice after a crash took its batch's answers
        assert 1 <= len((tmp_path / f"seed={i}" / "ran.txt").read_text()) <= 3


def test_workers_that_do_not_fork_derive_what_the_check_registered(multirun, monkeypatch):
    """A Dask worker gets the check's families with the launch (Spec.families) and derives the
    siblings itself: Hydra composes only their anchor there."""
    import pickle

    m = multirun(["controller=paper", "disturbance=none,step", "seed=0,1", "hydra.mode=MULTIRUN"])
    hydra_lines = tuple(OmegaConf.to_container(m.config.hydra.overrides.hydra))
    parse = Parsed()
    steps = list(dict.fromkeys(hydra_lines + tuple(o.input_line for o in parse(job) if is_config_step(o, m.spec.groups))
                               for job in m.jobs()))
    compose.compose_step.cache_clear()
    compose.compose_steps(steps)
    spec = batching.make_spec(HydraContext(config_loader=m.loader, callbacks=None), wmr_cli._job, m.config,
                              forked=False)
    assert spec.families[0] == {steps[1]: steps[0]}
    sent = pickle.loads(pickle.dumps(spec.families))  # what the worker receives
    compose.compose_step.cache_clear()  # the worker: nothing composed, nothing registered
    calls = []
    hydra_compose = compose.compose_config
    monkeypatch.setattr(compose, "compose_config", lambda o, **k: calls.append(tuple(o)) or hydra_compose(o, **k))
    batching.WORKER.token = None
    batching.WORKER.enter(type(spec)(**{**spec.__dict__, "families": sent}))
    got = compose.compose_step(steps[1])
    assert calls == [steps[0]]  # the anchor by Hydra; the sibling derived from it
    assert OmegaConf.to_yaml(got) == OmegaConf.to_yaml(hydra_compose(list(steps[1]), return_hydra_config=True))
    compose.compose_step.cache_clear()
