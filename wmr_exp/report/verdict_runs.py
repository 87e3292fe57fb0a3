"""The few extra runs the verdicts need besides the sweep (issue 21, point 5), run by the experiment
layer's own command line and read like any sweep.

* ``paper_setup``: the paper's own setup (section 5: q(0), its 20 s horizon, no disturbance and the
  default sinusoid, no drawn instance) for ``paper``, ``paper_deadzone`` and ``no_adapt``;
* ``loops_dt``: the paper preset's kinematic loop (15) with its own inner loop (23)+(22) and with the
  ``ideal`` inner loop (mu = mu_c), at dt = 2, 1, 0.5 and 0.2 ms, on the paper's setup over the
  sweep's horizon: whether a failure is the outer loop's, and whether it is a sampled-data effect.

They live in the sweep's folder, in ``.verdicts/NAME/`` (a hidden folder: the sweep's own run
collection skips it), each a sweep of its own (``metrics.parquet``, run folders, multirun.yaml).
They are run when the sweep's config asks (``report.verdict_runs: true``; conf/sweep/disturbance.yaml
does) and they are missing or older than the sweep's ``metrics.parquet``; the command's cache reuses
any finished run. Both commands run at once, while the report computes its statistics.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..names import SUMMARY

FOLDER = ".verdicts"
TIMEOUT = 600.0
DTS = (0.002, 0.001, 0.0005, 0.0002)


def grids(horizon: float) -> dict[str, list[str]]:
    """The companion sweeps: name -> the overrides of its command."""
    h = f"{horizon:g}" if math.isfinite(horizon) and horizon > 0 else "60"
    return {
        "paper_setup": ["controller=paper,paper_deadzone,no_adapt", "disturbance=none,sinusoidal", "scenario=fixed",
                        "sim.duration=20"],
        "loops_dt": ["controller=paper", "controller/inner=asmc,ideal", "sim.dt=" + ",".join(f"{d:g}" for d in DTS),
                     "disturbance=none", "scenario=fixed", f"sim.duration={h}"],
    }


def folder(root: Path, name: str) -> Path:
    return Path(root) / FOLDER / name


def stale(root: Path, name: str) -> bool:
    """Missing, or older than the sweep's own metrics.parquet."""
    mine = folder(root, name) / SUMMARY
    try:
        return mine.stat().st_mtime_ns < (Path(root) / SUMMARY).stat().st_mtime_ns
    except OSError:
        return True


def _env() -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("WMR_EXP_LAUNCHER")}
    pkg_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(p for p in (pkg_root, os.environ.get("PYTHONPATH")) if p)
    return env


@dataclass
class Launch:
    """The companion commands started (or nothing to do); :meth:`wait` returns their problems."""

    root: Path
    procs: dict[str, tuple[subprocess.Popen, object]] = field(default_factory=dict)
    problems: list[str] = field(default_factory=list)

    def wait(self, timeout: float = TIMEOUT) -> list[str]:
        for name, (proc, err) in self.procs.items():
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                self.problems.append(f"{name}: did not finish within {timeout:g} s")
                err.close()
                continue
            if proc.returncode != 0:
                err.seek(0)
                tail = err.read().decode("utf-8", "replace").strip().splitlines()[-1:] or [""]
                self.problems.append(f"{name}: exit {proc.returncode} ({tail[0][:200]})")
            err.close()
        self.procs = {}
        return self.problems


def start(root: Path, horizon: float, wanted: bool) -> Launch:
    """Start the companion sweeps that are stale (when ``wanted``); return at once."""
    out = Launch(Path(root))
    if not wanted:
        return out
    for name, overrides in grids(horizon).items():
        if not stale(root, name):
            continue
        target = folder(root, name).resolve()   # absolute: the command runs in the caller's working directory
        target.parent.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, "-m", "wmr_exp", "-m", *overrides, f"hydra.sweep.dir={target}", "sweep.report=false",
               "output.mcap=false"]
        err = tempfile.TemporaryFile()
        try:
            proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, env=_env())
        except OSError as exc:
            err.close()
            out.problems.append(f"{name}: cannot start ({exc})")
            continue
        out.procs[name] = (proc, err)
    return out


def load(root: Path) -> dict:
    """The companion sweeps present: name -> :class:`.load.Sweep` (unreadable ones left out)."""
    from .errors import ReportInputError
    from .load import load_sweep

    out = {}
    for name in grids(math.nan):
        d = folder(root, name)
        if (d / SUMMARY).is_file():
            try:
                out[name] = load_sweep(d, claims="on")
            except ReportInputError:
                continue
    return out
