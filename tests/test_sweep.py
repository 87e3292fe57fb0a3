"""Sweeps through the real CLI: folder layout, metrics.parquet, reuse, failures, launchers."""

from __future__ import annotations

import io
import json
import math
import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from sweep_util import ROOT, cli, metrics_files, read_json
from wmr_exp.core.columns import COLUMNS
from wmr_exp.core.metrics import METRIC_NAMES
from wmr_exp.experiment.sweep.collect import collect
from wmr_exp.experiment.sweep.progress import Progress, record

SPEC_COLUMNS = ["t", "x", "y", "theta", "x_ref", "y_ref", "theta_ref", "x_e", "y_e", "theta_e", "v", "omega",
                "v_c", "omega_c", "tau_1", "tau_2", "s_1", "s_2", "xi_0", "xi_1", "xi_2", "d_1", "d_2"]
BASIC = ["hydra/launcher=basic", "sweep.report=false"]


@pytest.fixture(scope="module")
def small_sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("small") / "sweep"
    proc = cli("-m", "controller=paper,kanayama_only", "disturbance=none,step", "seed=0", "sim.duration=6",
               f"hydra.sweep.dir={d}", *BASIC, check=True)
    return d, proc


@pytest.mark.xdist_group("sweep-small")
def test_sweep_writes_a_folder_per_run_and_metrics_parquet(small_sweep):
    d, proc = small_sweep
    runs = metrics_files(d)
    # Hydra's override_dirname: every task override, sorted; sweep/report/cache keys left out
    assert sorted(runs) == sorted(f"controller={c},disturbance={x},seed=0,sim.duration=6"
                                  for c in ("paper", "kanayama_only") for x in ("none", "step"))
    df = pd.read_parquet(d / "metrics.parquet")
    assert len(df) == 4 and sorted(df["run_dir"]) == sorted(runs)
    assert {"controller", "disturbance", "seed", "status", "error", "wall_time", "run_id", *METRIC_NAMES} <= set(df)
    for _, row in df.iterrows():
        rec = read_json(d / row["run_dir"] / "metrics.json")
        assert row["controller"] == row["run_dir"].split(",")[0].split("=")[1]
        for m in METRIC_NAMES:
            a, b = row[m], rec[m]
            assert (math.isnan(a) and math.isnan(b)) or a == b, m
        assert row["status"] == rec["status"] == "ok"
    assert "4 runs: 4 ok, 0 diverged, 0 failed" in proc.stdout


@pytest.mark.xdist_group("sweep-small")
def test_run_folder_contents(small_sweep):
    d, _ = small_sweep
    rd = d / "controller=paper,disturbance=step,seed=0,sim.duration=6"
    for name in ("timeseries.parquet", "metrics.json", "provenance.json", "config.yaml", "run.mcap",
                 ".hydra/config.yaml", ".hydra/overrides.yaml"):
        assert (rd / name).is_file(), name
    ts = pd.read_parquet(rd / "timeseries.parquet")
    assert list(ts.columns) == list(COLUMNS) and set(SPEC_COLUMNS) <= set(ts.columns)
    assert len(ts) == 6000 and np.allclose(np.diff(ts["t"]), 1e-3)
    # the step disturbance (wmr_exp/core/disturbances/step.py): F = 2 N, T = 1 N m from t0 = 5 s
    assert np.all(ts.loc[ts.t < 5.0, ["d_1", "d_2"]].to_numpy() == 0.0)
    assert np.allclose(ts.loc[ts.t >= 5.0, ["d_1", "d_2"]].to_numpy(), [2.0, 1.0])
    prov = read_json(rd / "provenance.json")
    for key in ("git_commit", "git_dirty", "python", "host", "seed", "overrides", "command", "run_id",
                "version_numpy", "version_numba", "code_hash"):
        assert key in prov
    assert prov["run_id"] == read_json(rd / "metrics.json")["run_id"]


@pytest.mark.xdist_group("sweep-small")
def test_duckdb_and_polars_read_metrics_parquet(small_sweep):
    duckdb = pytest.importorskip("duckdb")
    pl = pytest.importorskip("polars")
    d, _ = small_sweep
    path = str(d / "metrics.parquet")
    df = pd.read_parquet(path)
    q = duckdb.sql(f"SELECT controller, avg(iae_pos) AS m, count(*) AS n FROM '{path}' "
                   "GROUP BY controller ORDER BY controller").fetchall()
    expect = df.groupby("controller")["iae_pos"].agg(["mean", "count"]).sort_index()
    assert [(c, n) for c, _, n in q] == [(c, int(n)) for c, n in expect["count"].items()]
    assert np.allclose([m for _, m, _ in q], expect["mean"].to_numpy())
    pdf = pl.read_parquet(path)
    assert pdf.height == 4 and np.allclose(pdf["iae_pos"].to_numpy(), df["iae_pos"].to_numpy())


@pytest.mark.slow
def test_rerun_reuses_finished_runs_and_force_redoes(tmp_path):
    d = tmp_path / "s"
    args = ["-m", "controller=paper,classic_smc", "seed=0", "sim.duration=2", f"hydra.sweep.dir={d}", *BASIC]
    cli(*args, check=True)
    before = {k: p.stat().st_mtime_ns for k, p in metrics_files(d).items()}
    summary = (d / "metrics.parquet").stat().st_mtime_ns
    again = cli(*args, check=True)
    assert "2 reused" in again.stdout
    assert "all 2 runs finished earlier" in again.stderr  # nothing left: Hydra's launch is skipped
    assert {k: p.stat().st_mtime_ns for k, p in metrics_files(d).items()} == before
    assert (d / "metrics.parquet").stat().st_mtime_ns == summary  # unchanged content is not rewritten
    forced = cli(*args, "cache.force=true", check=True)
    assert "0 reused" in forced.stdout
    after = {k: p.stat().st_mtime_ns for k, p in metrics_files(d).items()}
    assert set(after) == set(before) and all(after[k] > before[k] for k in before)
    # a changed value gives a different identity: the run is redone, not reused
    changed = cli("-m", "controller=paper,classic_smc", "seed=0", "sim.duration=2", "plant.m=4.5",
                  f"hydra.sweep.dir={tmp_path / 'c'}", *BASIC, check=True)
    ids = {read_json(p)["run_id"] for p in metrics_files(tmp_path / "c").values()}
    assert ids.isdisjoint({read_json(p)["run_id"] for p in metrics_files(d).values()})
    assert "0 reused" in changed.stdout


@pytest.mark.slow
def test_run_whose_data_did_not_reach_the_disk_is_redone(tmp_path):
    # as after a power cut: metrics.json is there, timeseries.parquet lost its content
    d = tmp_path / "s"
    args = ["-m", "controller=paper,classic_smc", "seed=0", "sim.duration=1", f"hydra.sweep.dir={d}", *BASIC]
    cli(*args, check=True)
    victim = next(iter(metrics_files(d).values())).parent / "timeseries.parquet"
    victim.write_bytes(b"")
    again = cli(*args, check=True)
    assert "1 reused" in again.stdout
    assert len(pd.read_parquet(victim)) == 1000


@pytest.mark.slow
def test_failed_and_diverged_runs_are_recorded_and_the_sweep_goes_on(tmp_path):
    d = tmp_path / "s"
    args = ["-m", "controller=paper,classic_smc,kanayama_only", "seed=0", "sim.duration=40",
            f"hydra.sweep.dir={d}", *BASIC]
    # make one run fail inside the job: its series file cannot be written (a folder is in the way)
    blocker = d / "controller=classic_smc,seed=0,sim.duration=40" / "timeseries.parquet"
    blocker.mkdir(parents=True)
    proc = cli(*args)
    assert proc.returncode == 0, proc.stderr
    df = pd.read_parquet(d / "metrics.parquet").set_index("controller")
    assert df.loc["paper", "status"] == "diverged"  # plain adaptation blows up at ~33 s (README)
    assert 30.0 < df.loc["paper", "t_diverge"] < 40.0 and math.isnan(df.loc["paper", "iae_pos"])
    assert df.loc["classic_smc", "status"] == "failed"
    assert "IsADirectoryError" in df.loc["classic_smc", "error"]
    assert (blocker.parent / "error.txt").is_file()
    assert df.loc["kanayama_only", "status"] == "ok" and math.isfinite(df.loc["kanayama_only", "iae_pos"])
    assert "3 runs: 1 ok, 1 diverged, 1 failed" in proc.stdout
    # re-run: the failed run is tried again, the finished ones are reused
    blocker.rmdir()
    again = cli(*args)
    assert again.returncode == 0 and "2 reused" in again.stdout
    df2 = pd.read_parquet(d / "metrics.parquet").set_index("controller")
    assert df2.loc["classic_smc", "status"] == "ok"


def test_every_run_failed_exits_nonzero(tmp_path):
    d = tmp_path / "s"
    for c in ("paper", "no_adapt"):
        (d / f"controller={c},sim.duration=1" / "timeseries.parquet").mkdir(parents=True)
    proc = cli("-m", "controller=paper,no_adapt", "sim.duration=1", f"hydra.sweep.dir={d}", *BASIC)
    assert proc.returncode != 0
    assert "2 runs: 0 ok, 0 diverged, 2 failed" in proc.stdout
    assert "every run failed" in proc.stderr


def test_invalid_sweep_value_stops_before_any_run(tmp_path):
    d = tmp_path / "s"
    proc = cli("-m", "controller=paper,no_adapt", "plant.m=1,-2", f"hydra.sweep.dir={d}", *BASIC)
    assert proc.returncode == 2
    assert "config error: plant.m = -2: must be > 0" in proc.stderr and "Traceback" not in proc.stderr
    assert not d.exists()


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["basic", "wmr_exp"])
def test_sigkill_mid_sweep_then_resume(tmp_path, launcher):
    d = tmp_path / "s"
    args = [sys.executable, "-m", "wmr_exp", "-m", "controller=paper,no_adapt,classic_smc,kanayama_only",
            "seed=0,1,2", "sim.duration=20", f"hydra.sweep.dir={d}", f"hydra/launcher={launcher}", "sweep.report=false"]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        if sum(len(p.read_text().splitlines()) for p in (d / ".journal").glob("*.jsonl")) >= 4:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = metrics_files(d)
    assert 4 <= len(finished) < 12
    for k, p in finished.items():  # whatever is marked finished is complete and readable
        rec = read_json(p)
        assert rec["status"] == "ok"
        assert len(pd.read_parquet(p.parent / "timeseries.parquet")) == 20000
    before = {k: p.stat().st_mtime_ns for k, p in finished.items()}
    again = cli(*args[3:], check=True)
    df = pd.read_parquet(d / "metrics.parquet")
    assert len(df) == 12 and df["run_dir"].is_unique and set(df["status"]) == {"ok"}
    assert f"{len(finished)} reused" in again.stdout
    assert {k: metrics_files(d)[k].stat().st_mtime_ns for k in before} == before


@pytest.mark.xdist_group("sweep-small")
def test_collect_rebuilds_metrics_parquet(small_sweep, tmp_path):
    d, _ = small_sweep
    original = pd.read_parquet(d / "metrics.parquet")
    (d / "metrics.parquet").unlink()
    proc = subprocess.run([sys.executable, "-m", "wmr_exp.experiment.sweep.collect", str(d)], capture_output=True, text=True)
    assert proc.returncode == 0 and "4 runs" in proc.stdout
    pd.testing.assert_frame_equal(pd.read_parquet(d / "metrics.parquet"), original)
    bad = subprocess.run([sys.executable, "-m", "wmr_exp.experiment.sweep.collect", str(tmp_path / "nope")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "no such sweep folder" in bad.stderr


@pytest.mark.xdist_group("sweep-small")
def test_metrics_parquet_from_the_journal_equals_reading_every_folder(small_sweep, tmp_path):
    import shutil

    d = tmp_path / "copy"
    shutil.copytree(small_sweep[0], d)
    full = collect(d, write=False, full=True)
    pd.testing.assert_frame_equal(collect(d, write=False), full)
    assert len(list((d / ".journal").glob("*.jsonl"))) == 1  # compacted by the multirun's aggregation
    # a run rewritten since (here by hand) is read from its folder, not taken from the journal
    victim = d / full["run_dir"][0] / "metrics.json"
    rec = read_json(victim)
    rec["iae_pos"] = 123.0
    time.sleep(0.01)
    victim.write_text(json.dumps(rec))
    again = collect(d)
    assert again.loc[0, "iae_pos"] == 123.0
    pd.testing.assert_frame_equal(again, collect(d, write=False, full=True))
    # a torn last line (a kill mid-write) is skipped; a run folder gone is a row gone
    with open(d / ".journal" / "rows.jsonl", "ab") as fh:
        fh.write(b'{"run": "x", "status": "ok", "rec": {')
    shutil.rmtree(d / full["run_dir"][1])
    pd.testing.assert_frame_equal(collect(d), collect(d, write=False, full=True))
    assert len(pd.read_parquet(d / "metrics.parquet")) == 3


def test_eta_is_the_rate_since_the_first_finished_run(tmp_path):
    now = [0.0]
    p = Progress(tmp_path, total=10, name="x", stream=io.StringIO(), interval=100, clock=lambda: now[0]).start()
    assert p.eta() is None
    now[0] = 30.0  # 30 s of start-up (compiling, workers) before the first run ends
    record(tmp_path, "r0", "ok", 1.0, False)
    p.poll()
    for i in range(4):  # then a run every 2 s (two workers: 4 s a run each)
        now[0] += 2.0
        record(tmp_path, f"r{i + 1}", "ok", 4.0, False)
    p.poll()
    assert p.eta() == pytest.approx(5 * 2.0)  # 5 left at 2 s (elapsed / done would say 38 s)
    record(tmp_path, "r5", "ok", 0.0, True)  # a reused run: done, but not a sample of the rate
    p.poll()
    assert p.eta() == pytest.approx(4 * 2.0) and "6/10 done" in p.line() and "1 reused" in p.line()


@pytest.mark.xdist_group("sweep-small")
def test_progress_lines_when_not_a_terminal(small_sweep, tmp_path):
    _, proc = small_sweep
    lines = [ln for ln in proc.stderr.splitlines() if "] [" in ln and "/4]" in ln]
    assert [ln.split("] [")[1].split("]")[0] for ln in lines] == ["1/4", "2/4", "3/4", "4/4"]
    # the same with batches on two worker processes: every run once, counted in order
    proc = cli("-m", "controller=paper,kanayama_only", "seed=0,1,2", "sim.duration=1", f"hydra.sweep.dir={tmp_path}",
               "hydra/launcher=wmr_exp", "hydra.launcher.n_jobs=2", "hydra.launcher.batch_size=2",
               "sweep.report=false", check=True)
    lines = [ln for ln in proc.stderr.splitlines() if "] [" in ln and "/6]" in ln]
    assert [ln.split("] [")[1].split("]")[0] for ln in lines] == [f"{i}/6" for i in range(1, 7)]
    assert sorted(ln.split("] ")[2].split(":")[0] for ln in lines) == sorted(metrics_files(tmp_path))


def test_log_gets_the_summary_line_with_eta_every_summary_every_seconds(tmp_path):
    now, out = [0.0], io.StringIO()  # not a terminal: a log (Slurm, nohup, CI)
    p = Progress(tmp_path, total=8, name="log", stream=out, interval=100, clock=lambda: now[0],
                 summary_every=10.0).start()
    summaries = lambda: [ln for ln in out.getvalue().splitlines() if ln.startswith("[log] ") and "ETA" in ln]
    for i in range(3):  # a run every 3 s: a summary once 10 s have passed since the last one
        now[0] += 3.0
        record(tmp_path, f"r{i}", "ok" if i else "failed", 3.0, False)
        p.poll()
    assert summaries() == []  # 9 s: none yet
    now[0] += 3.0
    record(tmp_path, "r3", "ok", 3.0, False)
    p.poll()
    # 12 s, 4 of 8 done; the rate from the first run (at 3 s): 3 runs in 9 s, 4 left -> 12 s
    assert summaries() == ["[log] 4/8 done, 1 failed, 0 diverged, 0 reused | elapsed 0:00:12, ETA 0:00:12"]
    now[0] += 20.0
    p.poll()  # nothing finished: no line
    assert len(summaries()) == 1
    per_run = [ln for ln in out.getvalue().splitlines() if ln.startswith("[log] [")]
    assert [ln.split("] [")[1].split("]")[0] for ln in per_run] == [f"{i}/8" for i in range(1, 5)]
    now[0] += 10.0
    record(tmp_path, "r4", "diverged", 3.0, False)
    p.poll()  # 42 s: 4 runs in 39 s since the first, 3 left -> 29.25 s
    assert summaries()[-1] == "[log] 5/8 done, 1 failed, 1 diverged, 0 reused | elapsed 0:00:42, ETA 0:00:29"
    p.stop()


def test_live_progress_line_on_a_terminal(tmp_path):
    class Tty(io.StringIO):
        def isatty(self):
            return True

    out = Tty()
    p = Progress(tmp_path, total=3, name="demo", stream=out, interval=10).start()
    record(tmp_path, "a", "ok", 0.1, False)
    record(tmp_path, "b", "failed", 0.1, False)
    p.poll()
    assert "\r" in out.getvalue() and "2/3 done, 1 failed" in out.getvalue() and "ETA" in out.getvalue()
    record(tmp_path, "c", "ok", 0.0, True)
    p.stop()
    assert "3/3 done, 1 failed, 0 diverged, 1 reused" in out.getvalue()


@pytest.mark.slow
def test_joblib_launcher_and_compiled_core_loaded_not_recompiled(tmp_path):
    d = tmp_path / "s"
    cache = tmp_path / "numba-cache"  # cold: nothing compiled yet
    proc = cli("-m", "controller=paper,no_adapt,classic_smc,kanayama_only", "sim.duration=2",
               f"hydra.sweep.dir={d}", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2", "sweep.report=false",
               env={"NUMBA_DEBUG_CACHE": "1", "NUMBA_CACHE_DIR": str(cache)}, check=True)
    assert len(pd.read_parquet(d / "metrics.parquet")) == 4
    lines = (proc.stdout + proc.stderr).splitlines()
    saved = [ln for ln in lines if "data saved" in ln and "simulate_kernel" in ln]
    loaded = [ln for ln in lines if "data loaded" in ln and "simulate_kernel" in ln]
    # one engine per pair of loops (paper+asmc for paper and no_adapt, paper+smc, kanayama+velocity),
    # each compiled once, by the launching process; the workers load them from the cache
    pairs = [re.search(r"(torque_[a-z_]+)_[0-9a-f]{16}\.simulate_kernel", ln).group(1) for ln in saved]
    assert sorted(pairs) == ["torque_kanayama_velocity", "torque_paper_asmc", "torque_paper_smc"], saved
    assert len(loaded) >= 1, lines[-20:]


@pytest.mark.slow
def test_submitit_local_launcher(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    d = tmp_path / "s"
    cli("-m", "controller=paper,kanayama_only", "sim.duration=2", f"hydra.sweep.dir={d}",
        "hydra/launcher=submitit_local", "hydra.launcher.timeout_min=5", "sweep.report=false", check=True,
        timeout=600)
    df = pd.read_parquet(d / "metrics.parquet")
    assert len(df) == 2 and set(df["status"]) == {"ok"}


def test_ray_launcher(tmp_path):
    pytest.importorskip("ray", reason="Ray is optional: pip install 'wmr_exp[ray]'")
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    d = tmp_path / "s"
    cli("-m", "controller=paper,kanayama_only", "sim.duration=2", f"hydra.sweep.dir={d}",
        "hydra/launcher=ray", "sweep.report=false", check=True, timeout=600)
    assert len(pd.read_parquet(d / "metrics.parquet")) == 2


@pytest.mark.xdist_group("sweep-small")
def test_real_run_mcap_validates_against_its_schemas(small_sweep):
    jsonschema = pytest.importorskip("jsonschema")
    from mcap.reader import make_reader

    d, _ = small_sweep
    rd = d / "controller=paper,disturbance=step,seed=0,sim.duration=6"
    vendored = ROOT / "wmr_exp" / "experiment" / "io" / "foxglove_schemas"
    ts = pd.read_parquet(rd / "timeseries.parquet")
    with open(rd / "run.mcap", "rb") as fh:
        reader = make_reader(fh)
        topics, times = {}, {}
        for schema, channel, message in reader.iter_messages():
            if schema.name.startswith("foxglove."):
                assert schema.data == (vendored / f"{schema.name.split('.', 1)[1]}.json").read_bytes()
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            topics[channel.topic] = schema.name
            times.setdefault(channel.topic, []).append(message.log_time)
        fh.seek(0)
        meta = {m.name: dict(m.metadata) for m in make_reader(fh).iter_metadata()}
    assert topics["/robot/pose"] == "foxglove.PoseInFrame" and topics["/tf"] == "foxglove.FrameTransform"
    assert topics["/paths"] == "foxglove.SceneUpdate"
    assert {"/errors", "/velocity", "/torque", "/sliding", "/adaptive", "/disturbance"} <= set(topics)
    pose_t = np.array(times["/robot/pose"])
    assert pose_t[0] == 0 and pose_t[-1] == round(ts["t"].iloc[-1] * 1e9)
    assert np.all(np.diff(pose_t) > 0)
    assert np.allclose(np.diff(pose_t)[:-1], 1e8)  # 10 Hz default log rate, simulated clock
    assert meta["provenance"]["run_id"] == read_json(rd / "metrics.json")["run_id"]


def test_validation_jobs_cover_every_line_with_the_fewest_group_choices():
    """Beyond 64 jobs, a grid is validated on its diagonal: every value of every axis once,
    max(len(axis)) jobs and so few group combinations; any other list by first use."""
    import itertools

    from wmr_exp.experiment.sweep.plan import validation_jobs

    ctrl, dist, seeds = ([f"controller={c}" for c in "abcdefg"], [f"disturbance={d}" for d in "pqrstuv"],
                         [f"seed={s}" for s in range(14)])
    grid = [list(j) for j in itertools.product(ctrl, dist, seeds)]
    picked = validation_jobs(grid)
    assert len(picked) == 14 and all(job in grid for job in picked)
    assert {line for job in picked for line in job} == set(ctrl + dist + seeds)
    assert len({(job[0], job[1]) for job in picked}) == 7      # first use would compose 13
    small = grid[:64]
    assert validation_jobs(small) == small                     # all of them up to 64
    odd = grid[:300] + [["controller=z", "disturbance=p", "seed=0"]]  # not a product: first use
    picked = validation_jobs(odd)
    assert {line for job in picked for line in job} == {line for job in odd for line in job}
    assert all(job in odd for job in picked)


def test_the_last_round_of_batches_is_cut_finer_and_keeps_every_job():
    """49 batches of 14 on 2 workers would end 25 against 24 (one worker idle for a whole batch
    at the end); the last 2 are cut into quarter-batch pieces, the jobs and their order kept."""
    from wmr_exp.experiment.sweep.plan import group_batches, split_tail

    jobs = [(i, [f"controller={i // 14}", f"seed={i % 14}"]) for i in range(49 * 14)]
    batches = group_batches(jobs, lambda ov: (ov[0],), 64)
    assert len(batches) == 49 and all(len(b) == 14 for _, b in batches)
    cut = split_tail(batches, 2)
    assert [j for _, b in cut for j in b] == jobs                      # every job once, in order
    assert all(step == (b[0][1][0],) and all(j[1][0] == step[0] for j in b) for step, b in cut)
    assert cut[:47] == batches[:47] and [len(b) for _, b in cut[47:]] == [4, 4, 4, 2] * 2
    # the finish: batches taken as workers come free (equal cost a job): the two end within
    # one piece of each other, not a whole batch
    def finish(plan):
        free = [0, 0]
        for _, b in plan:
            w = free.index(min(free))
            free[w] += len(b)
        return abs(free[0] - free[1])
    assert finish(batches) == 14 and finish(cut) <= 4
    assert split_tail(batches, 1) == batches and split_tail(batches[:1], 2) == batches[:1]
