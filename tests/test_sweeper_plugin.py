"""The wmr_exp sweeper: the basic sweeper's grid on Hydra's public Sweeper interface, checked
by wmr_exp instead of a second Hydra composition of every job."""

import json
import os

import pandas as pd
import pytest
from hydra._internal.config_loader_impl import ConfigLoaderImpl
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.core.plugins import Plugins
from hydra.plugins.sweeper import Sweeper

from wmr_exp import cli
from wmr_exp.experiment.config import ConfigError
from wmr_exp.experiment.compose import ConfSource, Parser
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
    assert expand(params, args, Parser()) == want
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
    """Count Hydra's compositions in this process and the ones it forks (the launcher's
    workers): its launchers' (load_sweep_config) and wmr_exp's (the Compose API on conf/), the
    cache of this process's composer emptied first."""
    from wmr_exp.experiment import compose

    calls = Calls(tmp_path / "compositions.jsonl")
    original, original_load = ConfigLoaderImpl.load_sweep_config, ConfSource.load

    def counting(self, master_config, sweep_overrides):
        calls.append(sweep_overrides)
        return original(self, master_config, sweep_overrides)

    def counting_load(self, lines):
        calls.append(lines)
        return original_load(self, lines)

    monkeypatch.setattr(ConfigLoaderImpl, "load_sweep_config", counting)
    monkeypatch.setattr(ConfSource, "load", counting_load)
    compose.conf_composer.cache_clear()
    monkeypatch.setattr("sys.argv", ["wmr_exp"])
    yield calls
    compose.conf_composer.cache_clear()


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


def test_the_wmr_exp_launcher_composes_each_combination_once(tmp_path, compositions):
    d = tmp_path / "s"
    assert cli.main(["-m", "controller=paper,no_adapt", "seed=0,1,2", "sim.duration=0.3", f"hydra.sweep.dir={d}",
                     "sweep.report=false", "hydra/launcher=wmr_exp", "hydra.launcher.n_jobs=1"]) == 0
    assert len(pd.read_parquet(d / "metrics.parquet")) == 6
    # the check: the command's base and one a combination of group choices (2); the launcher:
    # the same two combinations, once each, not once a job (6)
    launcher = [c for c in compositions if c in (["controller=paper"], ["controller=no_adapt"])]
    assert len(compositions) == 5 and len(launcher) == 4, compositions


def test_the_check_names_the_mistake():
    sw = discovered()(max_batch_size=None, params=None)
    with pytest.raises(ConfigError, match="plant.m = -1"):
        sw.validate_batch_is_legal([["plant.m=1"], ["plant.m=-1"]])
    sw.validate_batch_is_legal([["seed=0"], ["seed=1"]])  # good jobs pass
