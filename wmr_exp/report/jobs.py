"""The per-run figures (and the series pass, :mod:`.series_pass`) as independent jobs, run in a few
worker processes when there are many.

A job names a scenario and, per controller, the runs that may represent it (lowest seed
first). It reads the first series that can be read (a bounded number of tries), draws the
scenario's figures and returns them with the files it could not read. Results are taken
in job order, so the report does not depend on which worker finished first.

Workers are fresh interpreters (``python -m wmr_exp.report.jobs``, jobs in and results out
as pickles on stdin/stdout), not forks or ``multiprocessing`` children: nothing of the
caller (its threads, its ``__main__``) is copied or re-run. While they draw, the calling
process computes the statistics and the sweep-level figures. A worker that fails has its
jobs redone in the calling process. ``WMR_EXP_REPORT_JOBS=1`` draws everything in the
calling process.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

SERIES_TRIES = 3   # runs tried per controller and scenario when a series is unreadable
MIN_PARALLEL = 3   # fewer jobs than this: not worth starting workers (each imports for ~1 s)
MAX_WORKERS = 4
ENV_JOBS = "WMR_EXP_REPORT_JOBS"


@dataclass
class ScenarioJob:
    index: int
    name: str
    slug: str
    candidates: list[tuple[str, list[tuple]]]   # (controller, [(run_dir, seed, status, t_fail), ...])
    look: object                                 # scenario_figs.Look: colours, dashes, surfaces
    t_transient: float = 5.0
    why: str = ""             # which seed is drawn, and why


@dataclass
class ScenarioFigures:
    figs: list = field(default_factory=list)
    problems: list[dict] = field(default_factory=list)     # {run_dir, file, reason}
    unreadable: list[str] = field(default_factory=list)    # run folders whose series could not be read
    missing: list[str] = field(default_factory=list)       # controllers with no readable series
    shown: dict[str, int] = field(default_factory=dict)    # controller -> seed shown
    facts: dict[str, dict] = field(default_factory=dict)   # controller -> run_facts.run_facts


def run_scenario_job(root: str, job: ScenarioJob) -> ScenarioFigures:
    from . import figures as F
    from . import scenario_figs as S
    from .load import SeriesError, read_series_and_loops
    from .run_facts import run_facts

    out = ScenarioFigures()
    runs = []
    for controller, cands in job.candidates:
        for run_dir, seed, status, t_fail in cands[:SERIES_TRIES]:
            try:
                series, loops = read_series_and_loops(Path(root), run_dir)
            except SeriesError as exc:
                out.problems.append({"run_dir": run_dir, "file": exc.file, "reason": exc.reason})
                out.unreadable.append(run_dir)
                continue
            run = S.Run(controller, seed, series, status, t_fail, loops)
            runs.append(run)
            out.shown[controller] = seed
            out.facts[controller] = run_facts(run, job.t_transient)
            break
        else:
            out.missing.append(controller)
    if runs:
        seeds = set(out.shown.values())
        where = (f"seed {next(iter(seeds))}" if len(seeds) == 1
                 else "seeds " + ", ".join(f"{c}: {s}" for c, s in out.shown.items()))
        with F.style():
            out.figs = S.scenario_figures(job.name, runs, job.look, job.slug, where)
    return out


def run_job(root: str, job):
    """A job of either kind: a scenario's figures, or anything with a ``run(root)`` (a series chunk)."""
    return job.run(root) if hasattr(job, "run") else run_scenario_job(root, job)


def workers_for(n_jobs: int) -> int:
    env = os.environ.get(ENV_JOBS, "").strip()
    if env.isdigit() and int(env) >= 1:
        return min(int(env), max(1, n_jobs))
    if n_jobs < MIN_PARALLEL:
        return 1
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, MAX_WORKERS, n_jobs))


class Workers:
    """Start the jobs (in workers when worthwhile), in phases: each worker does its share of phase 0, sends
    those results, then its share of phase 1, and so on; :meth:`results` waits for one phase and returns
    its results in job order (the caller can use phase 0's while phase 1 is still being drawn)."""

    def __init__(self, root: str, jobs: list, *later: list):
        self.root, self.phases = root, [list(jobs), *map(list, later)]
        self.procs: list[tuple[subprocess.Popen, list[list[int]], object]] = []
        self.done: list[bool] = [False] * len(self.phases)
        self.alive: list[bool] = []
        n = workers_for(sum(len(p) for p in self.phases))
        if n <= 1:
            return
        pkg_root = str(Path(__file__).resolve().parents[2])
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in (pkg_root, os.environ.get("PYTHONPATH")) if p))
        for w in range(n):
            idx = [list(range(w, len(phase), n)) for phase in self.phases]  # round robin: jobs cost about the same
            err = tempfile.TemporaryFile()
            try:
                proc = subprocess.Popen([sys.executable, "-m", "wmr_exp.report.jobs"], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=err, env=env)
                share = [[phase[i] for i in ix] for phase, ix in zip(self.phases, idx)]
                proc.stdin.write(pickle.dumps((root, share), protocol=pickle.HIGHEST_PROTOCOL))
                proc.stdin.close()
            except OSError:
                err.close()
                continue  # these jobs are done in results()
            self.procs.append((proc, idx, err))
        self.alive = [True] * len(self.procs)

    def results(self, phase: int = 0) -> list:
        """Phase ``phase``'s results in job order (phases are read in order; a failed worker's jobs are
        redone here)."""
        got: dict[int, object] = {}
        for k, (proc, idx, err) in enumerate(self.procs):
            if not self.alive[k]:
                continue
            try:
                head = proc.stdout.read(8)
                if len(head) < 8:
                    raise EOFError
                data = proc.stdout.read(int.from_bytes(head, "little"))
                for i, res in zip(idx[phase], pickle.loads(data)):
                    got[i] = res
            except (OSError, pickle.UnpicklingError, EOFError, ValueError):
                self.alive[k] = False
        self.done[phase] = True
        if all(self.done):
            self._finish()
        return [got[i] if i in got else run_job(self.root, job) for i, job in enumerate(self.phases[phase])]

    def _finish(self) -> None:
        for proc, _, err in self.procs:
            try:
                proc.stdout.close()
                proc.wait()
            finally:
                err.close()
        self.procs = []

    def close(self) -> None:
        for proc, _, err in self.procs:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
            proc.stdout.close()
            err.close()
        self.procs = []


def _worker() -> int:
    # run as __main__: use the module under its importable name, so results unpickle in the caller
    from wmr_exp.report import jobs as module

    root, phases = pickle.loads(sys.stdin.buffer.read())
    for jobs in phases:   # one frame a phase: its length, then its pickled results
        data = pickle.dumps([module.run_job(root, job) for job in jobs], protocol=pickle.HIGHEST_PROTOCOL)
        sys.stdout.buffer.write(len(data).to_bytes(8, "little") + data)
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(_worker())
