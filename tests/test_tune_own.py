"""Tuning a controller of one's own (issue 22, done-when): a loop package written here (not the
worked example), installed by pip into a folder of its own, tuned from a folder outside the
repository with ``+tune=<its preset>``; the tuned preset, its record and Optuna's journal are
written, only the inner loop's gains are searched, and the header's commands work (the
package's presets and the tuned folder are on Hydra's search path without ``hydra.searchpath``)."""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import sys
import textwrap

import pytest
import yaml

PYPROJECT = """
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "pd-own"
version = "0.1.0"
dependencies = ["wmr_exp"]

[project.entry-points."wmr_exp.controllers"]
pd_own = "pd_own.loop"

[tool.setuptools.packages.find]
include = ["pd_own*"]

[tool.setuptools.package-data]
pd_own = ["conf/*/*.yaml"]
"""

LOOP = '''
"""A proportional torque loop: tau = G^-1 (mu_c' + k_v v_e, omega_c' + k_w omega_e)."""
from dataclasses import dataclass

from wmr_exp.core.controllers import inner_loop, num
from wmr_exp.core.model import g_inverse


@dataclass
class PdOwn:
    k_v: float = num(4.0, gt=0.0, unit="1/s", search=(0.5, 40.0, "log"))
    k_w: float = num(4.0, gt=0.0, unit="1/s", search=(0.5, 40.0, "log"))


@inner_loop("pd_own", PdOwn)
def step(p, z, u):
    tau_1, tau_2 = g_inverse(u.dv_c + p.k_v * u.v_e, u.domega_c + p.k_w * u.omega_e, u.m, u.I, u.b, u.r)
    return tau_1, tau_2, z, ()
'''

PRESET = """
defaults:
  - outer: paper
  - inner: pd_own
  - _self_
name: pd_own
"""


def _py(args, cwd, site, timeout=600):
    env = {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "PYTHONPATH": str(site)}
    return subprocess.run([sys.executable, *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.slow
def test_a_loop_package_of_ones_own_is_tuned_from_outside_the_repository(tmp_path):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    src = tmp_path / "src"
    (src / "pd_own" / "conf" / "controller").mkdir(parents=True)
    (src / "pyproject.toml").write_text(textwrap.dedent(PYPROJECT))
    (src / "pd_own" / "__init__.py").write_text("")
    (src / "pd_own" / "conf" / "__init__.py").write_text("")
    (src / "pd_own" / "loop.py").write_text(textwrap.dedent(LOOP))
    (src / "pd_own" / "conf" / "controller" / "pd_own.yaml").write_text(textwrap.dedent(PRESET))
    site = tmp_path / "site"
    pip = _py(["-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", site, src], tmp_path,
              site)
    assert pip.returncode == 0, pip.stderr[-2000:]
    work = tmp_path / "work"
    work.mkdir()
    args = ["+tune=pd_own", "tune.n_trials=6", "sim.duration=6",
            "tune.train.seeds=[1000]"]
    proc = _py(["-m", "wmr_exp", *args], work, site)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    text = (work / "outputs/tuned/pd_own.yaml").read_text()
    preset = yaml.safe_load(text)
    rec = json.loads((work / "outputs/tuned/pd_own.json").read_text())
    assert preset["name"] == "pd_own_tuned" and rec["budget"]["completed"] == 6
    assert rec["searched"]["parts"] == ["inner"] and set(rec["space"]) == {"controller.inner.k_v",
                                                                            "controller.inner.k_w"}
    assert preset["outer"] == "paper" or preset["outer"].get("kind", "paper") == "paper"  # the outer loop as set
    for key, g in rec["space"].items():
        assert g["low"] <= preset["inner"][key.split(".")[-1]] <= g["high"]
    study = optuna.load_study(study_name="tune_pd_own", storage=JournalStorage(JournalFileBackend(
        str(work / "outputs/tune/pd_own/study.log"))))
    assert sum(t.state.name == "COMPLETE" for t in study.trials) == 6
    # the command the header names runs as written (here: the tuned preset, one short run)
    retune, use = (ln.split("python -m wmr_exp ", 1)[1] for ln in text.splitlines()[:2])
    assert retune.startswith("+tune=pd_own "), retune  # the package's conf/ is on the search path by itself
    cmd = shlex.split(use)
    assert cmd == ["controller=tuned/pd_own"], use
    run = _py(["-m", "wmr_exp", *cmd, "sim.duration=1", "output.mcap=false", "hydra.run.dir=use"], work, site)
    assert run.returncode == 0 and "ok in" in run.stdout, run.stdout[-1500:] + run.stderr[-2000:]
    inner = yaml.safe_load((work / "use/config.yaml").read_text())["controller"]["inner"]
    assert (inner["k_v"], inner["k_w"]) == (preset["inner"]["k_v"], preset["inner"]["k_w"])


if __name__ == "__main__":
    sys.exit(pytest.main([__file__]))
