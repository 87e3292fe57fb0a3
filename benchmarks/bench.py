"""wmr_exp speed benchmark: prints figures and ratios measured in this run, on this machine.

    python benchmarks/bench.py            # everything (~10 minutes on 2 cores, 10,000 runs included)
    python benchmarks/bench.py --no-10k   # the scaling up to 1,000 runs only
    python benchmarks/bench.py --quick    # engine, baseline, run(), per-run cost only

Targets (issues 2-4, 12, 13): engine <= 0.8 us/step and >= 100x the plain numpy baseline, no
slower with the loops generic (issue 12); cold compile <= 2 s (cached after), per pair of
loops; wmr_exp.run on a 200 s horizon at the same speed end to end; per run in a multirun,
the cost outside the simulation <= 2x the simulation (20 s run); the default sweep end to end
<= 1.0x a plain multiprocessing.Pool script over the same jobs (benchmarks/plain_pool.py) and
<= 150 s with its report (issue 10);
outputs <= 1 MB per run; cost linear in the number of runs up to 10,000, with the launching
process's memory bounded; reports of 1,000 / 10,000 runs in <= 30 / 60 s.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable


def children_cpu() -> float:
    """CPU seconds (user + system) of the finished child processes so far, their children included."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def best_of(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def load_baseline():
    spec = importlib.util.spec_from_file_location("baseline_numpy", ROOT / "benchmarks" / "baseline_numpy.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


EXAMPLE = ROOT / "examples" / "my_controller"  # a loop of one's own, outside the package
OWN_LOOP = {"kind": "power_rate", "module": "my_controller.power_rate"}


def compile_times(inner: dict, repeats: int = 5) -> tuple[list[float], float]:
    """Cold compiles of the engine for outer loop (15) and ``inner`` (each in a fresh process
    with an empty Numba cache) and a cached load."""
    code = ("import time; from wmr_exp.experiment.config import validate; from wmr_exp.core.simulate import simulate;"
            f"r = validate({{'controller': {{'outer': {{'kind': 'paper'}}, 'inner': {inner!r}}},"
            " 'trajectory': {'kind': 'circle'}, 'sim': {'duration': 0.01}});"
            "t = time.perf_counter(); simulate(*r); print(time.perf_counter() - t)")
    colds, warm = [], 0.0
    for i in range(repeats):
        cache = tempfile.mkdtemp(prefix="numba-cache-")
        env = {**os.environ, "NUMBA_CACHE_DIR": cache,
               "PYTHONPATH": os.pathsep.join(filter(None, [str(EXAMPLE), os.environ.get("PYTHONPATH")]))}
        colds.append(float(subprocess.run([PY, "-c", code], env=env, capture_output=True, text=True,
                                          check=True).stdout))
        if i == 0:
            warm = float(subprocess.run([PY, "-c", code], env=env, capture_output=True, text=True,
                                        check=True).stdout)
        shutil.rmtree(cache, ignore_errors=True)
    return colds, warm


def kernel_speed(cfg: dict, repeat: int = 7) -> tuple[float, float]:
    """(engine kernel, simulate() including the reference and metrics), in us per step, best of
    ``repeat``; the kernel is timed around :func:`wmr_exp.core.engine_build.call`."""
    from wmr_exp.experiment.config import validate
    from wmr_exp.core import engine_build
    from wmr_exp.core import simulate as S

    run_cfg, traj = validate(cfg)
    S.simulate(run_cfg, traj)  # compile or load the pair's engine
    n = run_cfg.sim.n_steps
    best = [float("inf")]
    call = engine_build.call

    def timed_call(*args):
        t0 = time.perf_counter()
        out = call(*args)
        best[0] = min(best[0], time.perf_counter() - t0)
        return out

    engine_build.call = timed_call
    try:
        t_sim = best_of(lambda: S.simulate(run_cfg, traj), repeat)
    finally:
        engine_build.call = call
    return best[0] / n * 1e6, t_sim / n * 1e6


def engine_section() -> float:
    from wmr_exp.experiment.compose import compose_plain

    # two rounds, best of both: the first timing after the cold compiles above read up to
    # 0.42 us/step where the same engine measures 0.24 alone
    rounds = [kernel_speed(compose_plain([])) for _ in range(2)]
    us_kernel, us_sim = min(r[0] for r in rounds), min(r[1] for r in rounds)
    print(f"engine   paper preset, 20 s at 1 kHz: kernel {us_kernel:.3f} us/step "
          f"(target <= 0.8; 0.25-0.29 before the engine was generated per pair of loops); simulate() incl. "
          f"reference and metrics {us_sim:.3f} us/step")
    sys.path.insert(0, str(EXAMPLE))
    pairs = []
    for label, overrides, inner in (("paper+smc", ["controller=classic_smc"], None),
                                    ("kanayama+velocity", ["controller=kanayama_only"], None),
                                    ("paper+super_twisting", ["controller=super_twisting"], None),
                                    ("paper+power_rate (examples/my_controller, outside the package)", [], OWN_LOOP)):
        try:
            cfg = compose_plain(overrides)
        except Exception:  # noqa: BLE001 - a preset this checkout does not have
            continue
        if inner is not None:
            cfg["controller"]["inner"] = dict(inner)
        pairs.append(f"{label} {kernel_speed(cfg)[0]:.3f}")
    print(f"engine   other pairs of loops, kernel us/step: {'; '.join(pairs)}")
    return us_kernel


def baseline_section(us_engine: float) -> None:
    base = load_baseline()
    duration = 2.0
    t = best_of(lambda: base.simulate_baseline(duration=duration), 3)
    us = t / (duration / 1e-3) * 1e6
    print(f"baseline plain per-step numpy (benchmarks/baseline_numpy.py), {duration:g} s: {us:.1f} us/step")
    print(f"ratio    baseline / engine = {us / us_engine:.0f}x (target >= 100x)")


def run_section() -> None:
    import wmr_exp

    for overrides, label in ((["controller=paper_deadzone", "sim.duration=200"], "paper_deadzone 200 s"),
                             (["controller=paper", "sim.duration=200"], "paper 200 s (diverges at ~33 s)"),
                             ([], "paper 20 s")):
        wmr_exp.run(overrides)
        timing = {}

        def once():
            t0 = time.perf_counter()
            r = wmr_exp.run(overrides)
            timing["steps"] = len(r.timeseries)
            timing["status"] = r.status
            return time.perf_counter() - t0

        t = best_of(once, 5)
        print(f"run()    {label}: {t * 1e3:.1f} ms for {timing['steps']} steps = "
              f"{t / timing['steps'] * 1e6:.3f} us/step end to end ({timing['status']}; composition, "
              f"simulation, metrics and DataFrame included)")


SIM_OVERRIDES = ["controller=paper", "disturbance=random"]  # a 20 s run


class SimTimer:
    """Best-of simulate() (reference, kernel, metrics) and write_run() for a 20 s run, in this
    process. ``sample()`` measures again and keeps the best; the per-run section samples before
    every sweep, so the simulation's best-of and the sweeps' best-of come from the same minutes
    (this VM's speed drifts by up to ~1.7x from one minute to the next)."""

    def __init__(self):
        from wmr_exp.core.simulate import simulate
        from wmr_exp.experiment.compose import compose_plain
        from wmr_exp.experiment.config import validate

        self._cfg = compose_plain([*SIM_OVERRIDES, "seed=1"])
        self._run_cfg, self._traj = validate(self._cfg)
        self._simulate = lambda: simulate(self._run_cfg, self._traj)
        self._sim = self._simulate()
        self.reset()

    def reset(self) -> None:
        self.t_sim = self.c_sim = self.t_write = float("inf")
        self.samples = 0

    def sample(self, repeat: int = 3) -> None:
        from wmr_exp.experiment.runner import write_run

        self.t_sim = min(self.t_sim, best_of(self._simulate, repeat))
        self.c_sim = min(self.c_sim, best_of_cpu(self._simulate, repeat))
        with tempfile.TemporaryDirectory(prefix="wmr-bench-w-") as d:
            self.t_write = min(self.t_write, best_of(
                lambda: write_run(Path(d) / "run", self._cfg, self._run_cfg, self._sim, SIM_OVERRIDES, 0.0), repeat))
        self.samples += repeat


def best_of_cpu(fn, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


LAST_CPU = {}  # CPU seconds of the last sweep() and plain() command, workers included


def sweep(args: list[str], sweep_dir: Path, rss: bool = False) -> float | tuple[float, float]:
    """Wall time of ``python -m wmr_exp ARGS`` (and the launching process's peak RSS in MB)."""
    # rss: the same main() through a -c that prints VmHWM, the peak RSS of this process's own
    # memory, at the end (ru_maxrss would also count the bench's memory at the fork before exec)
    code = ("import sys; from wmr_exp.cli import main; rc = main(sys.argv[1:]); "
            "hwm = [ln.split()[1] for ln in open('/proc/self/status') if ln.startswith('VmHWM:')]; "
            "print('MAXRSS', hwm[0] if hwm else 0, file=sys.stderr); sys.exit(rc)")
    command = [PY, "-c", code] if rss else [PY, "-m", "wmr_exp"]
    c0, t0 = children_cpu(), time.perf_counter()
    proc = subprocess.run([*command, *args, f"hydra.sweep.dir={sweep_dir}", "sweep.report=false"],
                          cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - t0
    LAST_CPU["sweep"] = children_cpu() - c0
    if proc.returncode:
        raise RuntimeError(f"sweep {args} failed:\n{proc.stderr[-3000:]}")
    if not rss:
        return wall
    kb = next(int(ln.split()[1]) for ln in proc.stderr.splitlines() if ln.startswith("MAXRSS"))
    return wall, kb / 1024


def per_run_section(tmp: Path, timer: SimTimer) -> None:
    """Per-run cost inside a multirun: the marginal wall time of one more job on one worker
    (N vs 1 jobs of a 20 s run), against the simulation alone; the same in CPU time (which
    other load on the machine disturbs less). N is larger for Dask, whose cluster start-up
    varies by a second from one sweep to the next; 129 jobs for the wmr_exp launcher too."""
    launchers = [("wmr_exp", ["hydra/launcher=wmr_exp", "hydra.launcher.n_jobs=1"], "wmr_exp launcher, in process", 129),
                 ("basic", ["hydra/launcher=basic"], "Hydra's basic launcher (Hydra composes every job)", 33)]
    if importlib.util.find_spec("distributed") is not None:
        launchers.append(("dask", ["hydra/launcher=dask", "hydra.launcher.n_workers=1"],
                          "Dask launcher, a LocalCluster of 1 worker process", 129))
    for name, extra, label, big in launchers:
        walls, cpus = {}, {}
        timer.reset()
        for n in (1, big):
            runs = []
            for k in range(3):  # best of 3: this VM's load moves single sweeps by 10-30 %
                timer.sample()
                runs.append((sweep(["-m", *SIM_OVERRIDES, f"seed=range({n})", *extra], tmp / f"per-{name}-{n}-{k}"),
                             LAST_CPU["sweep"]))
            walls[n], cpus[n] = min(r[0] for r in runs), min(r[1] for r in runs)
        timer.sample()
        t_job = (walls[big] - walls[1]) / (big - 1)
        c_job = (cpus[big] - cpus[1]) / (big - 1)
        t_sim, c_sim, t_write = timer.t_sim, timer.c_sim, timer.t_write
        target = " (target <= 2)" if name == "wmr_exp" else ""
        print(f"per run  {label} ({big} vs 1 jobs): {t_job * 1e3:.1f} ms a job = simulation {t_sim * 1e3:.1f} ms + "
              f"{(t_job - t_sim) * 1e3:.1f} ms outside it (of which writing the run folder {t_write * 1e3:.1f} ms; "
              f"simulation and writing best of {timer.samples}, measured between these sweeps)")
        print(f"         overhead / simulation = {(t_job - t_sim) / t_sim:.2f}{target}; in CPU time "
              f"{c_job * 1e3:.1f} ms a job, simulation {c_sim * 1e3:.1f} ms: {(c_job - c_sim) / c_sim:.2f}")


def dir_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def plain(sweep_dir: Path) -> float:
    c0, t0 = children_cpu(), time.perf_counter()
    subprocess.run([PY, str(ROOT / "benchmarks" / "plain_pool.py"), str(sweep_dir)], cwd=ROOT, check=True,
                   stdout=subprocess.DEVNULL)
    LAST_CPU["plain"] = children_cpu() - c0
    return time.perf_counter() - t0


def sweep_section(tmp: Path, pairs: int = 5) -> Path:
    """The default sweep end to end against benchmarks/plain_pool.py (multiprocessing.Pool(2)
    mapping wmr_exp.run over the same jobs): ``pairs`` pairs, run back to back, which of the
    two goes first alternating. This VM's speed drifts by 10-20 % within minutes (CPU times
    drift with it), so the figure is the median of the pairs' ratios; the ratio of the best
    times is printed too."""
    walls, plains, cpu, cpu_plain = [], [], [], []
    for k in range(pairs):
        for which in (("sweep", "plain") if k % 2 == 0 else ("plain", "sweep")):
            if which == "sweep":
                walls.append(sweep(["+sweep=disturbance"], tmp / f"disturbance-{k}"))
                cpu.append(LAST_CPU["sweep"])
            else:
                plains.append(plain(tmp / f"plain-{k}"))
                cpu_plain.append(LAST_CPU["plain"])
    d = tmp / "disturbance-0"
    runs = len(list(d.rglob("metrics.json")))
    ids = [{json.loads(p.read_text())["run_id"] for p in (tmp / k).rglob("metrics.json")} for k in ("disturbance-0", "plain-0")]
    assert ids[0] == ids[1] and len(ids[0]) == runs, "the plain script must run the sweep's runs"
    t_reuse = sweep(["+sweep=disturbance"], d)
    size = dir_bytes(d) / runs / 1e6
    ratios = [w / p for w, p in zip(walls, plains)]
    print(f"sweep    default sweep (+sweep=disturbance, {runs} runs, python -m wmr_exp, wmr_exp launcher on "
          f"{os.cpu_count()} cores): {', '.join(f'{w:.1f}' for w in walls)} s end to end; plain Pool("
          f"{os.cpu_count()}) script (benchmarks/plain_pool.py) {', '.join(f'{p:.1f}' for p in plains)} s")
    print(f"ratio    sweep / plain script = {np.median(ratios):.2f} (target <= 1.0; median of {pairs} back-to-back "
          f"pairs: {', '.join(f'{r:.2f}' for r in ratios)}; best times {min(walls) / min(plains):.2f}); in CPU "
          f"time {np.median([c / q for c, q in zip(cpu, cpu_plain)]):.2f}")
    print(f"         re-run reusing every run {t_reuse:.1f} s; {size:.2f} MB per run (target <= 1)")
    return d


def scaling_section(tmp: Path, sizes=(100, 1000, 10000)) -> Path:
    """Cost and the launching process's peak RSS against the number of runs (2 s runs,
    5 controllers x N/5 seeds), then aggregation of the biggest: incremental vs every folder."""
    from wmr_exp.experiment.sweep.collect import collect

    times, rows = [], []
    for n in sizes:
        d = tmp / f"scale{n}"
        t, rss = sweep(["-m", "controller=paper,paper_deadzone,no_adapt,kanayama_only,classic_smc",
                        f"seed=range({n // 5})", "sim.duration=2"], d, rss=True)
        times.append(t)
        rows.append((n, t, rss))
        print(f"scaling  {n:6d} runs in {t:7.1f} s = {t / n * 1e3:6.1f} ms a run (CPU {LAST_CPU['sweep'] / n * 1e3:.1f} "
              f"ms a run, workers included); launching process peak RSS {rss:.0f} MB", flush=True)
        if n != sizes[-1]:
            shutil.rmtree(d, ignore_errors=True)
    slope, intercept = np.polyfit(sizes, times, 1)
    worst = max(abs(t - (intercept + slope * n)) / t for n, t in zip(sizes, times))
    print(f"scaling  linear fit: {intercept:.1f} s start-up + {slope * 1e3:.1f} ms a run (worst residual "
          f"{100 * worst:.0f} % of the measured time)")
    big = tmp / f"scale{sizes[-1]}"
    t_inc = best_of(lambda: collect(big), 3)
    t_full = best_of(lambda: collect(big, write=False, full=True), 1)
    print(f"collect  metrics.parquet of {sizes[-1]} runs: {t_inc:.2f} s from the journal, {t_full:.2f} s reading "
          f"every run folder")
    return big


def report_section(sweep_dir: Path) -> None:
    try:
        from wmr_exp.report import render_report
        from wmr_exp.report.bench import synthetic_sweep
    except ImportError:
        print("report   (wmr_exp.report not available)")
        return
    t = best_of(lambda: render_report(sweep_dir), 1)
    print(f"report   {sweep_dir.name} sweep ({len(pd_rows(sweep_dir))} runs): {t:.1f} s")
    for n, target in ((1000, 30), (10000, 60)):
        big = synthetic_sweep(sweep_dir, n)
        t = best_of(lambda: render_report(big), 1)
        print(f"report   {n:,}-run sweep: {t:.1f} s (target <= {target} s)", flush=True)
        shutil.rmtree(big, ignore_errors=True)


def pd_rows(sweep_dir: Path):
    import pandas as pd

    return pd.read_parquet(sweep_dir / "metrics.parquet")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the sweeps, the scaling and the report")
    ap.add_argument("--no-10k", action="store_true", help="scale to 1,000 runs only")
    args = ap.parse_args()
    colds, warm = compile_times({"kind": "asmc"})
    print(f"compile  Numba engine paper+asmc, cold (empty cache, fresh process) x{len(colds)}: best {min(colds):.2f} s "
          f"(target <= 2 s; best-of, like every figure here), median {np.median(colds):.2f} s, worst "
          f"{max(colds):.2f} s; cached load {warm:.2f} s")
    colds, warm = compile_times(OWN_LOOP)
    print(f"compile  a loop of one's own (examples/my_controller: paper+power_rate), cold x{len(colds)}: best "
          f"{min(colds):.2f} s, median {np.median(colds):.2f} s (once per pair of loops and version of their "
          f"sources; cached after: {warm:.2f} s)")
    us = engine_section()
    baseline_section(us)
    run_section()
    with tempfile.TemporaryDirectory(prefix="wmr-bench-") as tmp:
        per_run_section(Path(tmp), SimTimer())
        if not args.quick:
            d = sweep_section(Path(tmp))
            report_section(d)
            scaling_section(Path(tmp), (100, 1000) if args.no_10k else (100, 1000, 10000))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
