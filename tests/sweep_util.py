"""Helpers for tests that drive the real CLI."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def cli(*args, cwd=ROOT, env=None, timeout=300, check=False):
    """Run ``python -m wmr_exp ARGS``; return the CompletedProcess (text)."""
    proc = subprocess.run([sys.executable, "-m", "wmr_exp", *map(str, args)], cwd=cwd, capture_output=True,
                          text=True, timeout=timeout, env={**os.environ, **(env or {})})
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}")
    return proc


# the archive tests' input: a real two-run sweep through the CLI (1 s runs, no MCAP, no report)
TINY = ("-m", "controller=paper,no_adapt", "sim.duration=1", "hydra/launcher=basic", "sweep.report=false",
        "output.mcap=false")


def tiny_sweep(tmp_path_factory, name: str) -> Path:
    """A copy (``<a new folder NAME>/tiny``) of the sweep ``TINY`` makes, which the CLI makes once a test
    session for every worker (``report_util.shared``); each caller may change its copy."""
    from report_util import shared

    src = shared(tmp_path_factory, "tiny", lambda d: cli(*TINY, f"hydra.sweep.dir={d}", check=True))
    dst = tmp_path_factory.mktemp(name) / "tiny"
    shutil.copytree(src, dst, symlinks=True)
    return dst


def metrics_files(sweep_dir: Path) -> dict[str, Path]:
    return {str(p.parent.relative_to(sweep_dir)): p for p in Path(sweep_dir).rglob("metrics.json")
            if ".hydra" not in p.parts}


def read_json(path: Path) -> dict:
    return json.loads(Path(path).read_text())
