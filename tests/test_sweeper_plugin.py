"""The wmr_exp sweeper plugin: Hydra's BasicSweeper, minus the second composition of every
job when ``python -m wmr_exp`` has validated the jobs already."""

import sys

import hydra._internal.core_plugins.basic_sweeper as basic
import pandas as pd
import pytest
from hydra.core.plugins import Plugins
from hydra.plugins.sweeper import Sweeper

from wmr_exp import cli


def discovered():
    """The class as Hydra's plugin scan loads it (the scan re-executes plugin modules, so
    classes are looked up after it)."""
    found = [c for c in Plugins.instance().discover(Sweeper) if c.__name__ == "WmrExpSweeper"]
    assert len(found) == 1 and issubclass(found[0], basic.BasicSweeper)
    return found[0]


@pytest.fixture
def hydra_checks(monkeypatch):
    """Record each call of Hydra's own batch check (BasicSweeper.validate_batch_is_legal)."""
    discovered()
    calls = []
    monkeypatch.setattr(basic.BasicSweeper, "validate_batch_is_legal", lambda self, batch: calls.append(len(batch)))
    monkeypatch.setattr(sys, "argv", ["wmr_exp"])
    return calls


def test_plugin_is_discovered_by_hydra():
    assert discovered().__module__ == "hydra_plugins.wmr_exp_sweeper.sweeper"


@pytest.mark.parametrize("sweeper, expected", [([], []), (["hydra/sweeper=basic"], [2])])
def test_cli_multirun_skips_hydras_second_composition(tmp_path, hydra_checks, sweeper, expected):
    d = tmp_path / "s"
    assert cli.main(["-m", "seed=0,1", "sim.duration=0.5", f"hydra.sweep.dir={d}", "sweep.report=false",
                     *sweeper]) == 0
    assert len(pd.read_parquet(d / "metrics.parquet")) == 2
    # wmr_exp's sweeper (the default) skips Hydra's check, which prevalidate() made redundant;
    # Hydra's basic sweeper runs it once for the batch of two jobs
    assert hydra_checks == expected
    assert cli.PREVALIDATED is False  # reset once the command ends


def test_outside_the_cli_it_is_hydras_basic_sweeper(hydra_checks):
    discovered()(max_batch_size=None, params=None).validate_batch_is_legal([["seed=0"], ["seed=1"]])
    assert hydra_checks == [2]
