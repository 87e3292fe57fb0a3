"""The wheel works outside the repository (issue 23): built from a copy of the source, installed
into a fresh venv in a temporary folder (its dependencies through a .pth file naming this
interpreter's site-packages, the wheel itself by ``pip install --no-deps``), and run from a folder
with no clone on the path: a single run, a small sweep with its report, ``--verify`` of its
archive, ``+tune`` with a tiny budget and Hydra's shell completion of ``wmr-exp``."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
SOURCE = ("pyproject.toml", "README.md", "LICENSE", "wmr_exp", "hydra_plugins", "conf", "report_templates",
          "pipelines")


def _major(name: str) -> int:
    try:
        return int(metadata.version(name).split(".")[0])
    except (metadata.PackageNotFoundError, ValueError):
        return 0


def _ok(proc: subprocess.CompletedProcess | subprocess.Popen, out: str = "") -> str:
    if isinstance(proc, subprocess.Popen):
        out, _ = proc.communicate(timeout=120)
    else:
        out = proc.stdout
    assert proc.returncode == 0, out[-3000:]
    return out


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A fresh venv holding the wheel: (its python, its wmr-exp, the environment to run them in)."""
    if _major("setuptools") < 77:  # pyproject's build-system (PEP 639 license); make's .venv has it
        pytest.skip("building the wheel offline needs setuptools >= 77 in this environment")
    base = tmp_path_factory.mktemp("wheel")
    src = base / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "build", "*.egg-info")
    for name in SOURCE:  # a copy, so that setuptools' build/ and egg-info stay out of the checkout
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, symlinks=True, ignore=ignore)
        else:
            shutil.copy2(path, src / name)
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "-q"]
    _ok(subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-w", base / "dist", src],
                       capture_output=True, text=True, cwd=base, timeout=120))
    wheel, = (base / "dist").glob("wmr_exp-*.whl")
    env_dir = base / "venv"
    _ok(subprocess.run([sys.executable, "-m", "venv", "--without-pip", env_dir], capture_output=True, text=True))
    python = env_dir / "bin" / "python"
    purelib = subprocess.run([python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                             capture_output=True, text=True, check=True).stdout.strip()
    deps = [p for p in sys.path if p.endswith(("site-packages", "dist-packages")) and Path(p).is_dir()]
    Path(purelib, "wmr_exp_test_deps.pth").write_text("".join(f"{p}\n" for p in deps))
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    _ok(subprocess.run([*pip, "--python", python, "install", "--no-deps", "--force-reinstall", wheel], env=env,
                       capture_output=True, text=True))
    work = base / "work"
    work.mkdir()
    return python, env_dir / "bin" / "wmr-exp", env, work


@pytest.mark.slow
def test_the_wheel_runs_outside_the_clone(venv):
    python, wmr_exp, env, work = venv

    def start(*args, exe=None, extra=None):
        return subprocess.Popen([str(exe or wmr_exp), *args], cwd=work, env={**env, **(extra or {})}, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT)

    where = subprocess.run([python, "-c", "import wmr_exp, wmr_exp.paths as p; print(wmr_exp.__file__); "
                            "print(p.CONF_DIR); print(p.REPO_DIR)"], cwd=work, env=env, capture_output=True,
                           text=True, check=True).stdout.split("\n")
    site = str(python.parent.parent)
    assert where[0].startswith(site) and where[1].startswith(site) and where[2] == "None", where

    # the sweep (with its report) runs while the single run, the study and the completion run beside it
    sweep = start("-m", "controller=paper,classic_smc", "sim.duration=2", "hydra.sweep.dir=sw", "sweep.report=true")
    single = start("sim.duration=1", "hydra.run.dir=run1")
    complete = start("-sc", "query=bash", extra={"COMP_LINE": "wmr-exp controller=", "COMP_POINT": "19"})
    assert "-> " in _ok(single) and json.loads((work / "run1" / "metrics.json").read_text())["status"] == "ok"
    words = _ok(complete).split()
    assert {"controller=paper", "controller=classic_smc", "controller=super_twisting"} <= set(words), words
    tune = start("+tune=classic_smc", "tune.n_trials=2", "sim.duration=6", "tune.train.seeds=[1000]")
    out = _ok(sweep)
    assert "2 runs: 2 ok" in out, out[-2000:]
    html = (work / "sw" / "report.html").read_text()
    assert "classic_smc" in html and (work / "sw" / "report.pdf").read_bytes()[:5] == b"%PDF-"
    assert len(pd.read_parquet(work / "sw" / "metrics.parquet")) == 2

    pack = subprocess.run([python, "-m", "wmr_exp.archive", "sw", "-o", "sw.zip"], cwd=work, env=env,
                          capture_output=True, text=True)
    _ok(pack)
    verify = subprocess.run([python, "-m", "wmr_exp.archive", "--verify", "sw.zip"], cwd=work, env=env,
                            capture_output=True, text=True)
    assert "verify: OK (every file checked" in _ok(verify), verify.stdout[-3000:]

    out = _ok(tune)  # 6 s runs: the objective's window [5 s, 6 s) is not empty
    record = json.loads((work / "outputs" / "tuned" / "classic_smc.json").read_text())
    trials = pd.read_parquet(work / "outputs" / "tuned" / "classic_smc.trials.parquet")
    assert "controller=tuned/classic_smc" in out and (work / "outputs" / "tuned" / "classic_smc.yaml").is_file()
    assert list(trials["trial"]) == [0, 1] and record["budget"]["completed"] == 2
    best = min(*trials["objective"], record["default"]["objective"])  # the default gains compete too
    assert record["best"]["objective"] == best < 100, record["best"]
    assert record["code"]["git_commit"] == "unknown"  # no checkout: the wheel's own code hash identifies it
