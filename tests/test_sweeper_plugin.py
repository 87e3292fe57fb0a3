"""The wmr_exp sweeper: the basic sweeper's grid on Hydra's public Sweeper interface, checked
by wmr_exp instead of a second Hydra composition of every job."""

import json
import os
import sys

import pandas as pd
import pytest
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.plugins import Plugins
from hydra.plugins.sweeper import Sweeper

from wmr_exp import cli
from wmr_exp.experiment.config import ConfigError
from wmr_exp.experiment.sweep.plan import expand


def discovered():
    """The class as Hydra's plugin scan loads it (the scan re-executes plugin modules)."""
    found = [c for c in Plugins.instance().discover(Sweeper) if c.__name__ == "WmrExpSweeper"]
    assert len(found) == 1
    return found[0]


def test_plugin_is_discovered_and_uses_only_hydras_public_interface():
    cls = discovered()
    assert cls.__module__ == "hydra_plugins.wmr_exp_sweeper.sweeper"
    assert issubclass(cls, Sweeper) and not issubclass(cls, BasicSweeper)
    assert all(not base.__module__.startswith("hydra._internal") for base in cls.__mro__)


@pytest.mark.parametrize("params, args", [
    ({"controller": "paper,no_adapt", "seed": "0,1,2"}, ["+sweep=disturbance"]),
    ({"controller": "paper,no_adapt", "seed": "0,1,2"}, ["seed=5", "disturbance=step,random"]),  # a key given twice
    ({}, ["seed=range(3)", "disturbance=[step,random]", "~cache", "plant.m=4.5"]),
])
def test_the_grid_is_the_basic_sweepers(params, args):
    lines = [f"{k}={v}" for k, v in params.items()] + args
    want = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(lines), None)[0]
    assert expand(params, args) == want
    sw = discovered()(max_batch_size=4, params=params)
    sw.hydra_context = type("Ctx", (), {"config_loader": None})()
    batches = sw.batches(args)
    assert [job for b in batches for job in b] == want and all(len(b) <= 4 for b in batches)


class Calls:
    """Override lists recorded in a file: by this process and by the processes it forks."""

    def __init__(self, path):
        self.path = path

    def append(self, overrides) -> None:
        with open(self.path, "a") as fh:
            fh.write(json.dumps({"pid": os.getpid(), "overrides": list(overrides)}) + "\n")

    def records(self) -> list:
        return [json.loads(ln) for ln in self.path.read_text().splitlines()] if self.path.exists() else []

    def _all(self) -> list:
        return [r["overrides"] for r in self.records()]

    def __iter__(self):
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())

    def __repr__(self) -> str:
        return repr(self._all())


@pytest.fixture
def compositions(monkeypatch, tmp_path):
    """Count Hydra's compositions of jobs in this process and the ones it forks (compose_steps'
    helper, the launcher's workers): its launchers' (load_sweep_config) and wmr_exp's
    (compose_config), the cache of compose_step emptied first."""
    from wmr_exp.experiment import compose

    calls = Calls(tmp_path / "compositions.jsonl")
    original = ConfigLoaderImpl.load_sweep_config
    original_compose = compose._compose

    def counting(self, master_config, sweep_overrides):
        calls.append(sweep_overrides)
        return original(self, master_config, sweep_overrides)

    def counting_compose(overrides, return_hydra_config=False):
        calls.append(overrides)
        return original_compose(overrides, return_hydra_config)

    monkeypatch.setattr(ConfigLoaderImpl, "load_sweep_config", counting)
    monkeypatch.setattr(compose, "_compose", counting_compose)
    compose.compose_step.cache_clear()
    compose._task_base.cache_clear()
    monkeypatch.setattr("sys.argv", ["wmr_exp"])
    return calls


@pytest.mark.parametrize("sweeper, per_job", [([], 1), (["hydra/sweeper=basic"], 2)])
def test_each_job_is_composed_once_not_twice(tmp_path, compositions, sweeper, per_job):
    d = tmp_path / "s"
    assert cli.main(["-m", "seed=0,1,2", "sim.duration=0.3", f"hydra.sweep.dir={d}", "sweep.report=false",
                     "hydra/launcher=basic", *sweeper]) == 0
    assert len(pd.read_parquet(d / "metrics.parquet")) == 3
    # Hydra's basic sweeper composes each job to check it, then its launcher again;
    # wmr_exp's checks the jobs itself (one composition a combination of group choices)
    per_job_calls = [c for c in compositions if any(o.startswith("seed=") for o in c)]
    assert len(per_job_calls) == 3 * per_job


def test_the_wmr_exp_launcher_reuses_the_checks_compositions(tmp_path, compositions):
    d = tmp_path / "s"
    assert cli.main(["-m", "controller=paper,no_adapt", "seed=0,1,2", "sim.duration=0.3", f"hydra.sweep.dir={d}",
                     "sweep.report=false", "hydra/launcher=wmr_exp", "hydra.launcher.n_jobs=1"]) == 0
    assert len(pd.read_parquet(d / "metrics.parquet")) == 6
    # one composition for the command's base, one a combination of group choices (2); the
    # launcher composes nothing more: the check's compositions are its jobs'
    assert len(compositions) == 3, compositions


def test_the_check_names_the_mistake():
    sw = discovered()(max_batch_size=None, params=None)
    with pytest.raises(ConfigError, match="plant.m = -1"):
        sw.validate_batch_is_legal([["plant.m=1"], ["plant.m=-1"]])
    sw.validate_batch_is_legal([["seed=0"], ["seed=1"]])  # good jobs pass


def test_the_compositions_of_the_helper_process_are_hydras(compositions):
    from omegaconf import OmegaConf

    from wmr_exp.experiment import compose

    steps = [("controller=paper", "disturbance=step"), ("controller=no_adapt",), ("controller=classic_smc",),
             ("controller=nope",)]
    compose.compose_steps(steps)
    assert all(s in compose._STEPS for s in steps[:2])  # the first half here, the rest on its way
    compose.compose_step(steps[2])  # asked for: what the helper made comes back, not composed again
    assert not compose._PENDING and all(s in compose._STEPS for s in steps[:3])
    assert ("controller=nope",) not in compose._STEPS  # left out: asked for, it raises its ConfigError
    made = {tuple(r["overrides"]): r["pid"] for r in compositions.records()}
    assert sorted(made) == sorted(steps) and len(compositions) == len(steps)  # each composed once
    if sys.platform == "linux" and (os.cpu_count() or 1) > 1:  # the second half by a forked helper
        assert {made[s] for s in steps[:2]} == {os.getpid()} and os.getpid() not in {made[s] for s in steps[2:]}
    with pytest.raises(ConfigError, match="controller"):
        compose.compose_step(("controller=nope",))
    sent_back = {s: OmegaConf.to_yaml(compose._STEPS[s]) for s in steps[:3]}
    compose.compose_step.cache_clear()
    for s in steps[:3]:  # what came back from the helper is what this process composes
        assert OmegaConf.to_yaml(compose.compose_step(s)) == sent_back[s], s
