"""wmr_exp speed benchmark: prints figures and ratios measured in this run, on this machine.

    python benchmarks/bench.py            # everything (a few minutes on 2 cores)
    python benchmarks/bench.py --quick    # engine, baseline, run(), per-run split only

Targets (issues 2-4, 12): engine <= 0.8 us/step and >= 100x the plain numpy baseline, no
slower with the loops generic (issue 12); cold compile <= 2 s (cached after), per pair of loops; wmr_exp.run on a 200 s horizon at the same speed end to end;
default disturbance sweep (455 runs of 60 s since issue 10) <= 150 s with its report on 2 cores;
outputs <= 1 MB per 20 s run; sweep
cost linear in the number of runs; a 1,000-run report in <= 30 s.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
PY = sys.executable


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

    us_kernel, us_sim = kernel_speed(compose_plain([]))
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


def split_section(tmp: Path) -> None:
    """Per-run cost inside a real multirun (basic launcher, one process), split into Hydra,
    simulation and writing, and the writers alone."""
    import pandas as pd
    import yaml

    from wmr_exp.experiment.compose import compose_plain
    from wmr_exp.experiment.runner import write_run
    from wmr_exp.experiment.config import validate
    from wmr_exp.core.simulate import simulate
    from wmr_exp.experiment.io.mcap_writer import write_run_mcap
    from wmr_exp.experiment.io.run_files import write_timeseries

    ov = ["controller=paper", "disturbance=random"]
    cfg = compose_plain([*ov, "seed=1"])
    run_cfg, traj = validate(cfg)
    holder = {}
    t_sim = best_of(lambda: holder.setdefault("sim", simulate(run_cfg, traj)), 5)
    sim = holder["sim"]
    df = pd.DataFrame(sim.series, copy=False)
    t_mcap = best_of(lambda: write_run_mcap(tmp / "run.mcap", df, config_yaml=yaml.safe_dump(cfg),
                                            provenance={}, log_rate_hz=run_cfg.output.log_rate_hz), 5)
    t_pq = best_of(lambda: write_timeseries(tmp / "ts.parquet", sim.series), 5)
    t_write = best_of(lambda: write_run(tmp / "run", cfg, run_cfg, sim, ov, 0.0), 5)  # the whole folder
    walls = {}
    for n in (1, 17):
        times = []
        for _ in range(2):  # best of two fresh sweeps
            d = tmp / f"split{n}-{len(times)}"
            times.append(sweep(["-m", *ov, f"seed=range({n})", "hydra/launcher=basic"], d))
        walls[n] = min(times)
    t_job = (walls[17] - walls[1]) / 16  # marginal cost of one more job, start-up excluded
    t_hydra = t_job - t_sim - t_write
    print(f"per run  in a multirun (basic launcher, 17 vs 1 jobs): {t_job * 1e3:.0f} ms a job = Hydra and the "
          f"job's bookkeeping {t_hydra * 1e3:.0f} ms (the launcher's composition, job set-up, .hydra files) "
          f"+ simulation and metrics {t_sim * 1e3:.1f} ms + writing the run folder {t_write * 1e3:.1f} ms "
          f"(MCAP alone {t_mcap * 1e3:.1f}, parquet alone {t_pq * 1e3:.1f})")
    print(f"         overhead / simulation = {(t_job - t_sim) / t_sim:.1f} (target <= 2); of it writing "
          f"{t_write / t_sim:.1f}, Hydra {t_hydra / t_sim:.1f}")


def sweep(args: list[str], sweep_dir: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([PY, "-m", "wmr_exp", *args, f"hydra.sweep.dir={sweep_dir}", "sweep.report=false"],
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def dir_bytes(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def sweep_section(tmp: Path) -> Path:
    d = tmp / "disturbance"
    t = sweep(["+sweep=disturbance"], d)
    runs = len(list(d.rglob("metrics.json")))
    t_reuse = sweep(["+sweep=disturbance"], d)
    size = dir_bytes(d) / runs / 1e6
    print(f"sweep    default disturbance sweep, joblib on {os.cpu_count()} cores: {runs} runs in {t:.1f} s "
          f"(target <= 150 s with the report); re-run reusing every run {t_reuse:.1f} s; {size:.2f} MB per run "
          f"of 60 s (target <= 1 MB per 20 s)")
    sizes, times = [], []
    for n_seeds, label in ((1, "1x"), (4, "4x"), (16, "16x")):
        seeds = ",".join(str(s) for s in range(n_seeds))
        dd = tmp / f"scale{n_seeds}"
        ts = sweep(["-m", "controller=paper,classic_smc", "disturbance=random", f"seed={seeds}",
                    "hydra/launcher=joblib"], dd)
        sizes.append(2 * n_seeds)
        times.append(ts)
        print(f"scaling  {label:>3}: {2 * n_seeds:3d} runs in {ts:6.1f} s")
    slope, intercept = np.polyfit(sizes, times, 1)
    worst = max(abs(t - (intercept + slope * n)) / t for n, t in zip(sizes, times))
    print(f"scaling  linear fit: {intercept:.1f} s start-up + {slope:.3f} s per run (worst residual "
          f"{100 * worst:.0f} % of the measured time)")
    return d


def report_section(sweep_dir: Path) -> None:
    try:
        from wmr_exp.report import render_report
    except ImportError:
        print("report   (wmr_exp.report not available)")
        return
    t = best_of(lambda: render_report(sweep_dir), 1)
    print(f"report   {sweep_dir.name} sweep ({len(list(sweep_dir.rglob('metrics.json')))} runs): {t:.1f} s")
    try:
        from wmr_exp.report.bench import synthetic_sweep  # optional helper for the 1,000-run case
    except ImportError:
        return
    big = synthetic_sweep(sweep_dir, 1000)
    t = best_of(lambda: render_report(big), 1)
    print(f"report   1,000-run sweep: {t:.1f} s (target <= 30 s)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the sweeps and the report")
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
        split_section(Path(tmp))
        if not args.quick:
            d = sweep_section(Path(tmp))
            report_section(d)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
