"""No failure inside one run ends a sweep, and every bad input is one line (issue 9, items 6-11).

Full disks and read-only folders are real where the machine allows it (a tmpfs or a read-only
bind mount in a user namespace, ``unshare -rm``) and injected otherwise; signals go to real
joblib sweeps, whose workers must be gone afterwards.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pandas as pd
import pytest

from sweep_util import ROOT, cli, metrics_files, read_json
from wmr_exp.cli import prevalidate
from wmr_exp.experiment.compose import compose_plain
from wmr_exp.experiment.config import validate
from wmr_exp.experiment.sweep.collect import collect
from wmr_exp.experiment.resolvers import adhoc_sweep_name

BASIC = ["hydra/launcher=basic", "sweep.report=false", "output.mcap=false"]
PY = sys.executable


def _no_traceback(proc) -> None:
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr[-3000:]


def _can_unshare() -> bool:
    if not shutil.which("unshare"):
        return False
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /mnt 2>/dev/null "
                            "|| mount -t tmpfs -o size=64k tmpfs /tmp"], capture_output=True)
    return probe.returncode == 0


needs_unshare = pytest.mark.skipif(not _can_unshare(), reason="needs unshare -rm and mount in a user namespace")


def _alive(pgid: int) -> list[str]:
    """Processes of the session ``pgid`` that are still running (zombies are dead)."""
    out = subprocess.run(["ps", "-eo", "pid=,pgid=,stat="], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if line.split()[1] == str(pgid) and not line.split()[2].startswith("Z")]


# ---------------------------------------------------------------- 6. failures that must not stop a sweep

def test_one_job_whose_interpolation_cannot_be_resolved_fails_alone(tmp_path):
    d = tmp_path / "s"
    proc = cli("-m", "controller.name=ok1,${oc.env:WMR_EXP_NOPE_UNSET},ok3", "sim.duration=0.5",
               f"hydra.sweep.dir={d}", *BASIC)
    assert proc.returncode == 0, proc.stderr
    _no_traceback(proc)
    df = pd.read_parquet(d / "metrics.parquet").set_index("controller.name")
    assert sorted(df["status"]) == ["failed", "ok", "ok"]
    failed = df[df["status"] == "failed"].iloc[0]
    assert "controller.name: cannot resolve an interpolation" in failed["error"]
    assert "WMR_EXP_NOPE_UNSET" in failed["error"]
    assert "3 runs: 2 ok, 0 diverged, 1 failed" in proc.stdout


def _inject(script: str, *args, cwd=ROOT):
    """Run ``python -m wmr_exp ARGS`` after ``script`` patched the process (basic launcher: the
    jobs run in it)."""
    code = textwrap.dedent(script) + "\nimport sys, wmr_exp.cli\nsys.exit(wmr_exp.cli.main(sys.argv[1:]))\n"
    return subprocess.run([PY, "-c", code, *map(str, args)], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_disk_full_even_for_the_failure_record(tmp_path):
    """ENOSPC in the run's files and again inside write_failed: one line for that run, the sweep goes on."""
    d = tmp_path / "s"
    proc = _inject("""
        import errno
        import wmr_exp.experiment.runner as R
        def guard(fn):
            def wrapped(path, *a, **k):
                if "classic_smc" in str(path):
                    raise OSError(errno.ENOSPC, "No space left on device", str(path))
                return fn(path, *a, **k)
            return wrapped
        R.write_timeseries, R.write_json = guard(R.write_timeseries), guard(R.write_json)
    """, "-m", "controller=paper,classic_smc,kanayama_only", "sim.duration=0.5", f"hydra.sweep.dir={d}", *BASIC)
    assert proc.returncode == 0, proc.stderr
    _no_traceback(proc)
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("wmr_exp: ") and "classic_smc" in ln]
    assert len(lines) == 1 and "No space left on device" in lines[0] and "a re-run will redo it" in lines[0]
    df = pd.read_parquet(d / "metrics.parquet")
    assert sorted(df["controller"]) == ["kanayama_only", "paper"] and set(df["status"]) == {"ok"}
    assert "1 could not be recorded" in proc.stdout
    assert not list(d.rglob("*.tmp"))


@pytest.mark.slow
@needs_unshare
def test_a_real_full_disk_ends_cleanly(tmp_path):
    d = tmp_path / "full"
    d.mkdir()
    script = (f"mount -t tmpfs -o size=300k tmpfs {d} && cd {ROOT} && {PY} -m wmr_exp -m "
              f"controller=paper,no_adapt,classic_smc,kanayama_only sim.duration=1 hydra.sweep.dir={d}/s "
              "hydra/launcher=basic sweep.report=false")
    proc = subprocess.run(["unshare", "-rm", "sh", "-c", script + f"; find {d} -name '*.tmp' | wc -l"],
                          capture_output=True, text=True, timeout=300)
    _no_traceback(proc)
    assert "No space left on device" in proc.stderr + proc.stdout
    assert proc.stdout.strip().splitlines()[-1] == "0"  # no temporary file left behind
    # the sweep's summary all the same: what was recorded, what could not be, what to run after
    summary = [ln for ln in proc.stderr.splitlines() if ln.startswith("wmr_exp: s: ")]
    assert len(summary) == 1 and re.search(r"\d+ runs: .*could not be recorded.*metrics\.parquet cannot be "
                                           r"written.*retry with python -m wmr_exp\.experiment\.sweep\.collect",
                                           summary[0]), proc.stderr[-2000:]


@pytest.mark.slow
@needs_unshare
def test_a_run_folder_that_cannot_be_written_fails_alone(tmp_path):
    d = tmp_path / "s"
    ro = d / "controller=no_adapt,output.mcap=False,sim.duration=0.5"
    ro.mkdir(parents=True)
    script = (f"mount --bind -o ro '{ro}' '{ro}' && cd {ROOT} && {PY} -m wmr_exp -m controller=paper,no_adapt,"
              f"classic_smc sim.duration=0.5 hydra.sweep.dir={d} hydra/launcher=basic sweep.report=false "
              "output.mcap=false")
    proc = subprocess.run(["unshare", "-rm", "sh", "-c", script], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    _no_traceback(proc)
    assert "Read-only file system" in proc.stderr and "a re-run will redo it" in proc.stderr
    df = pd.read_parquet(d / "metrics.parquet")
    assert sorted(df["controller"]) == ["classic_smc", "paper"]


def test_nothing_writable_is_one_line_and_nothing_starts(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the sweep folder should go\n")
    proc = cli("-m", "controller=paper,no_adapt", "sim.duration=0.5", f"hydra.sweep.dir={blocker}/s", *BASIC)
    assert proc.returncode == 1
    _no_traceback(proc)
    assert proc.stderr.strip().splitlines() == [ln for ln in proc.stderr.strip().splitlines()
                                                if ln.startswith("wmr_exp: cannot write in")]


# ---------------------------------------------------------------- 7. two identical sweeps into one folder

@pytest.mark.slow
def test_two_identical_sweeps_compute_each_run_once(tmp_path):
    d = tmp_path / "twin"
    args = ["-m", "controller=paper,no_adapt,classic_smc,kanayama_only", "sim.duration=1", f"hydra.sweep.dir={d}",
            *BASIC]
    with ThreadPoolExecutor(2) as ex:
        procs = list(ex.map(lambda _: cli(*args), range(2)))
    for proc in procs:
        assert proc.returncode == 0, proc.stderr
        _no_traceback(proc)
        counts = [ln.split("] [")[1].split("]")[0] for ln in proc.stderr.splitlines() if "] [" in ln]
        assert counts and all(int(c.split("/")[0]) <= int(c.split("/")[1]) == 4 for c in counts), counts
    computed = [ln.split("] ")[2].split(":")[0] for proc in procs for ln in proc.stderr.splitlines()
                if "] [" in ln and not ln.endswith("(reused)")]
    assert sorted(computed) == sorted(set(computed)) and len(computed) == 4  # each run once
    df = pd.read_parquet(d / "metrics.parquet")
    assert len(df) == 4 and set(df["status"]) == {"ok"}
    assert not list(d.rglob("*.tmp"))


# ---------------------------------------------------------------- 8. signals and orphans

def _start_sweep(d: Path, launcher: str = "joblib") -> subprocess.Popen:
    args = [PY, "-m", "wmr_exp", "-m", "controller=paper,no_adapt,classic_smc,kanayama_only", "seed=0,1",
            "sim.duration=20", f"hydra.sweep.dir={d}", f"hydra/launcher={launcher}", "hydra.launcher.n_jobs=2",
            "sweep.report=false", "output.mcap=false"]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and not any(p.stat().st_size for p in (d / ".journal").glob("*.jsonl")):
        time.sleep(0.05)
    assert list((d / ".journal").glob("*.jsonl")), "the sweep did not start"
    return proc


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["joblib", "wmr_exp"])
@pytest.mark.parametrize("how", ["SIGTERM", "SIGINT to the group (Ctrl-C)"])
def test_interrupted_joblib_sweep_stops_its_workers_and_says_what_finished(tmp_path, how, launcher):
    d = tmp_path / "s"
    proc = _start_sweep(d, launcher)
    if how == "SIGTERM":
        os.kill(proc.pid, signal.SIGTERM)
    else:
        os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == (143 if how == "SIGTERM" else 130), err[-2000:]
    assert "Traceback" not in err
    last = out.strip().splitlines()[-1]
    assert last.startswith("wmr_exp: interrupted (SIG") and "finished" in last and "re-run the same command" in last
    time.sleep(1)
    assert _alive(proc.pid) == []
    for p in metrics_files(d).values():  # what finished is complete
        assert read_json(p)["status"] == "ok"


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["joblib", "wmr_exp"])
def test_killed_launcher_takes_its_workers_with_it(tmp_path, launcher):
    proc = _start_sweep(tmp_path / "s", launcher)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    deadline = time.time() + 10
    while time.time() < deadline and _alive(proc.pid):
        time.sleep(0.2)
    assert _alive(proc.pid) == []


# A "worker" W whose "launcher" L is given by pid; W waits until it is orphaned (L ended), or
# runs at once, then asks die_with_parent as a joblib worker's first job does, then says it lives.
_WORKER = textwrap.dedent("""
    import os, sys, time
    from wmr_exp.experiment.lifecycle import die_with_parent
    launcher, marker, here, wait = int(sys.argv[1]), sys.argv[2], sys.argv[3] == "here", sys.argv[4] == "wait"
    while wait and os.getppid() == launcher:
        time.sleep(0.01)
    die_with_parent(launcher, here=here)
    open(marker, "w").write("alive")
""")


def _state(pid: int) -> str:
    try:
        stat = Path(f"/proc/{pid}/stat").read_bytes()
    except OSError:
        return "gone"
    return stat[stat.rindex(b")") + 2:][:1].decode()


@pytest.mark.parametrize("here", [True, False])
def test_a_worker_orphaned_before_its_first_job_ends_there(tmp_path, here):
    """The launcher L starts W and is SIGKILLed before W asks (L is a zombie while W looks: it
    counts as ended). W ends at once where L ran on this machine, and lives where it did not
    (another host's pid says nothing)."""
    marker = tmp_path / "alive"
    spawn = (f"import subprocess, sys, os; w = subprocess.Popen([sys.executable, '-c', {_WORKER!r}, str(os.getpid()), "
             f"{str(marker)!r}, {'here' if here else 'elsewhere'!r}, 'wait']); print(w.pid, flush=True); "
             "os.kill(os.getpid(), 9)")
    launcher = subprocess.Popen([PY, "-c", spawn], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    worker = int(launcher.stdout.readline())
    deadline = time.time() + 60
    while time.time() < deadline and _state(worker) not in ("gone", "Z") and not marker.exists():
        time.sleep(0.05)
    assert _state(launcher.pid) == "Z"  # not reaped yet: W saw a zombie
    launcher.wait()
    if here:
        time.sleep(0.5)
        assert not marker.exists() and _state(worker) in ("gone", "Z")
    else:
        assert marker.read_text() == "alive"


def test_a_worker_whose_launcher_runs_but_is_not_its_parent_lives(tmp_path):
    """A job in a process the launcher did not start itself (a Dask or submitit worker): this
    test's process plays the launcher, alive, and W's parent is another process."""
    marker = tmp_path / "alive"
    spawn = (f"import subprocess, sys; subprocess.run([sys.executable, '-c', {_WORKER!r}, '{os.getpid()}', "
             f"{str(marker)!r}, 'here', 'now'], check=True)")
    subprocess.run([PY, "-c", spawn], cwd=ROOT, check=True, timeout=120)
    assert marker.read_text() == "alive"


_GUARDED = textwrap.dedent("""
    import os, subprocess, sys, time
    from wmr_exp.experiment.lifecycle import workers_end_with_me
    os.environ["WMR_EXP_TEST_LAUNCHER"] = str(os.getpid())
    # a worker blocked for ever before it could ask for anything: it reads a pipe it also writes
    stuck = "import os; r, w = os.pipe(); print(os.getpid(), flush=True); os.read(r, 1)"
    with workers_end_with_me("WMR_EXP_TEST_LAUNCHER"):
        worker = subprocess.Popen([sys.executable, "-c", stuck], stdout=subprocess.PIPE, text=True)
        print(worker.stdout.readline().strip(), flush=True)
        if sys.argv[1] == "killed":
            time.sleep(600)
    print("left", flush=True)
""")


@pytest.mark.parametrize("how", ["killed", "left"])
def test_workers_that_cannot_ask_end_with_a_killed_launcher(tmp_path, how):
    """A SIGKILLed launcher's workers that never asked for the parent-death signal are ended by
    its watchdog; a launcher that leaves the block normally leaves them alone."""
    launcher = subprocess.Popen([PY, "-c", _GUARDED, how], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    worker = int(launcher.stdout.readline())
    try:
        if how == "killed":
            os.kill(launcher.pid, signal.SIGKILL)
        launcher.wait(timeout=60)
        deadline = time.time() + (20 if how == "killed" else 2)  # "left": time to do wrong
        while time.time() < deadline and _state(worker) not in ("gone", "Z"):
            time.sleep(0.05)
        if how == "killed":
            assert _state(worker) in ("gone", "Z")
        else:
            assert launcher.stdout.read().strip() == "left" and _state(worker) not in ("gone", "Z")
    finally:
        if _state(worker) not in ("gone", "Z"):
            os.kill(worker, signal.SIGKILL)


# ---------------------------------------------------------------- 9. bounded runs, single runs

@pytest.mark.parametrize("override, shown", [
    ("sim.duration=1e5", "sim.duration / sim.dt = 100000 s / 0.001 s: 1e+08 samples, ~60 GB of memory"),
    ("sim.duration=1e9", "1e+12 samples"),
    ("sim.dt=1e-300", "sim.duration / sim.dt = 20 s / 1e-300 s: 2e+301 samples"),
    ("sim.dt=5e-324", "inf samples, more than any memory holds"),
])
def test_sample_count_and_memory_are_checked_before_the_run(override, shown, capsys):
    assert prevalidate([override])[0] == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and shown in err
    assert "the limit is 4 GB (limits.run_memory_gb), at most 6.67e+06 samples" in err


def test_the_memory_limit_is_a_setting_and_not_part_of_a_run():
    from wmr_exp.experiment.identity import run_id

    big = compose_plain(["sim.duration=1e4", "limits.run_memory_gb=8"])
    validate(big)  # 1e7 samples fit in 8 GB
    assert run_id(big) == run_id(compose_plain(["sim.duration=1e4"]))


def test_a_single_run_says_how_it_went(tmp_path):
    ok = cli("sim.duration=0.5", f"hydra.run.dir={tmp_path / 'ok'}", "output.mcap=false")
    assert ok.returncode == 0, ok.stderr
    lines = [ln for ln in ok.stdout.splitlines() if ln.startswith("wmr_exp: ")]
    assert len(lines) == 1 and lines[0].startswith("wmr_exp: ok in ") and str(tmp_path / "ok") in lines[0]
    assert "iae_pos" in lines[0] and lines[0] in (tmp_path / "ok" / "wmr_exp.log").read_text()
    bad = tmp_path / "bad"
    (bad / "timeseries.parquet").mkdir(parents=True)  # the series cannot be written: the run fails
    failed = cli("sim.duration=0.5", f"hydra.run.dir={bad}", "output.mcap=false")
    assert failed.returncode == 1
    _no_traceback(failed)
    lines = [ln for ln in failed.stderr.splitlines() if ln.startswith("wmr_exp: ")]
    assert len(lines) == 1 and lines[0].startswith("wmr_exp: failed: IsADirectoryError") and "error.txt" in lines[0]


# ---------------------------------------------------------------- 10. one-line errors, no run folder

def _csv(folder: Path) -> dict[str, Path]:
    wide = folder / "wide.csv"
    wide.write_text("t,x,y\n" + "1" * 140_000 + ",0,0\n")
    header = folder / "header.csv"
    header.write_text("t," + "SECRETSECRET" * 2000 + "\n1,2\n")
    underscore = folder / "underscore.csv"
    underscore.write_text("t,x,y\n" + "".join(f"{i},{'1_0' if i == 2 else i},0\n" for i in range(8)))
    huge = folder / "huge.csv"
    huge.write_text("t,x,y\n" + "".join(f"{i},{i}e300,0\n" for i in range(8)))
    return {"wide": wide, "header": header, "underscore": underscore, "huge": huge}


ONE_LINE = {
    "non_ascii_value": (["controller.name=ロボット"], "cannot parse this override"),
    "open_bracket": (["sim.duration=[1,2"], "cannot parse this override"),
    "huge_integer": (["plant.m=1" + "0" * 400], "a whole number of 401 digits: too large"),
    "denormal_dt": (["sim.dt=5e-324"], "inf samples"),
    "huge_csv_field": (["trajectory=csv", "trajectory.path={wide}"], "a field of over 131072 characters"),
    "long_csv_header": (["trajectory=csv", "trajectory.path={header}"], "a field of 24000 characters (at most 256)"),
    "unresolved_interpolation": (["controller.name=${oc.env:WMR_EXP_NOPE_UNSET}"], "cannot resolve this interpolation"),
    "seed_beyond_int64": (["seed=1" + "0" * 30], "must be <= 2^63 - 1"),
    # issue 19, point 4 and 5: values and overrides that gave tracebacks or were accepted
    "integer_beyond_digit_limit": (["plant.m=" + "9" * 5000], "plant.m = '9999"),
    "range_step_zero": (["-m", "seed=range(0,10,0)"], "needs a step other than 0"),
    "empty_range": (["-m", "seed=range(10,0)"], "an empty range: no job"),
    "too_many_jobs": (["-m", "seed=range(100000000)"], "limits.max_jobs = 100000: this multirun has 100,000,000 jobs"),
    "more_jobs_than_allowed": (["-m", "seed=range(20)", "limits.max_jobs=10"], "has 20 jobs (seed 20)"),
    "deleted_required_group": (["~controller"], "controller.outer = None: must select a loop"),
    "override_without_value": (["plant.m"], "plant.m = None: an override needs a value"),
    "n_jobs_zero": (["-m", "seed=0,1", "hydra.launcher.n_jobs=0"], "hydra.launcher.n_jobs = 0: must be -1"),
    "n_jobs_negative": (["-m", "seed=0,1", "hydra.launcher.n_jobs=-5"], "hydra.launcher.n_jobs = -5"),
    "batch_size_zero": (["-m", "seed=0,1", "hydra.launcher.batch_size=0"], "hydra.launcher.batch_size = 0"),
    "cache_force_not_boolean": (["cache.force=maybe"], "cache.force = 'maybe': must be true or false"),
    "report_claims_unknown": (["report.claims=maybe"], "report.claims = 'maybe': allowed: auto, on, off"),
    "report_verdict_runs_not_boolean": (["report.verdict_runs=2"], "report.verdict_runs = 2: must be true or false"),
    "report_reference_not_swept": (["-m", "controller=paper,no_adapt", "report.reference=classic_smc"],
                                   "report.reference = 'classic_smc': not a controller of this sweep; allowed: "
                                   "no_adapt, paper"),
    "report_not_boolean": (["-m", "seed=0,1", "sweep.report=sometimes"], "sweep.report = 'sometimes'"),
    "part_chosen_twice": (["disturbance=[step,step]"], "an option chosen twice"),
    "run_folder_name_too_long": (["controller.name=" + "x" * 300], "a folder name of"),
    "csv_number_with_underscore": (["trajectory=csv", "trajectory.path={underscore}"], "'1_0' is not a number"),
    "csv_reference_not_finite": (["trajectory=csv", "trajectory.path={huge}"], "the smoothed reference is not finite"),
    "reference_too_fast": (["trajectory.v_r=1e5"], "the reference's speed reaches 1e+05"),
}


def _args(case: str, files: dict) -> list[str]:
    out = []
    for a in ONE_LINE[case][0]:
        for name, path in files.items():
            a = a.replace("{" + name + "}", str(path))
        out.append(a)
    return out


@pytest.mark.parametrize("case", sorted(ONE_LINE))
def test_bad_input_is_one_line_exit_2(tmp_path, case, capsys):
    """What ``python -m wmr_exp`` checks before Hydra starts (in process: fast)."""
    assert prevalidate(_args(case, _csv(tmp_path)))[0] == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wmr_exp: config error: "), lines
    assert ONE_LINE[case][1] in lines[0], lines[0]
    assert len(lines[0]) < 400 and lines[0].count("SECRET") <= 7  # a bounded excerpt (40 characters)


def test_bad_input_through_the_command_line_leaves_no_run_folder(tmp_path):
    def run(case):
        cwd = tmp_path / case
        cwd.mkdir()
        return case, cwd, subprocess.run([PY, "-m", "wmr_exp", *_args(case, {})], cwd=cwd,
                                         capture_output=True, text=True, timeout=300,
                                         env={**os.environ, "PYTHONPATH": str(ROOT)})

    with ThreadPoolExecutor(2) as ex:
        # one case per place a check happens (the parser, interpolation, the groups, the sweep's
        # expansion); the other cases' lines are tested in process (test_bad_input_is_one_line_exit_2)
        results = list(ex.map(run, ["non_ascii_value", "unresolved_interpolation", "deleted_required_group",
                                    "range_step_zero"]))
    for case, cwd, proc in results:
        assert proc.returncode == 2, (case, proc.stderr[-2000:])
        _no_traceback(proc)
        assert len(proc.stderr.strip().splitlines()) == 1 and ONE_LINE[case][1] in proc.stderr, proc.stderr
        assert not (cwd / "outputs").exists(), case


def test_csv_is_bounded_and_built_once(tmp_path):
    from wmr_exp.core.trajectories import csv_waypoints as C

    big = tmp_path / "big.csv"
    with open(big, "w") as fh:
        fh.write("t,x,y\n")
        fh.write("".join(f"{i},{i},0\n" for i in range(C.MAX_ROWS + 1)))
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=f"more than {C.MAX_ROWS} data rows"):
        C.CsvWaypoints(big)
    assert time.perf_counter() - t0 < 10
    huge = tmp_path / "huge.csv"
    with open(huge, "wb") as fh:
        fh.truncate(C.MAX_BYTES + 10)  # sparse: a 16 MiB file costs nothing on disk
    with pytest.raises(ValueError, match="larger than 16 MiB"):
        C.CsvWaypoints(huge)
    env = tmp_path / "environ"
    env.write_bytes(b"HOME=/root\x00SECRET=x\x00")
    with pytest.raises(ValueError, match="not a text file") as err:
        C.CsvWaypoints(env)
    assert "SECRET" not in str(err.value)
    loop = ROOT / "conf" / "waypoints" / "loop.csv"
    cfg = compose_plain(["trajectory=csv", f"trajectory.path={loop}"])
    assert validate(cfg)[1] is validate(cfg)[1]  # validation and the run share one build


# ---------------------------------------------------------------- 11. smaller ones

def test_dotdot_in_a_value_cannot_leave_the_sweep_folder(tmp_path):
    d = tmp_path / "inner" / "s"
    proc = cli("-m", "controller.name=ok,../../../escaped_run", "sim.duration=0.5", f"hydra.sweep.dir={d}", *BASIC)
    assert proc.returncode == 2
    _no_traceback(proc)
    assert "a '..' in a swept value would put its run folder outside the sweep folder" in proc.stderr
    assert not any("escaped_run" in str(p) for p in tmp_path.rglob("*"))


def test_a_run_folder_name_longer_than_a_file_system_allows(capsys):
    assert prevalidate(["-m", "seed=0,1" + "0" * 300, "sim.duration=0.5"])[0] == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "the run folder's name would be 323 bytes" in err


def test_report_into_an_unwritable_place_is_one_line(tmp_path):
    from wmr_exp.experiment.runner import run

    d = tmp_path / "s"
    run(["sim.duration=0.5", "output.mcap=false"], output_dir=str(d / "controller=paper"))
    collect(d)
    blocker = tmp_path / "file"
    blocker.write_text("not a folder\n")
    proc = subprocess.run([PY, "-m", "wmr_exp.report", str(d), "--out", str(blocker / "out"), "--no-pdf"],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1
    _no_traceback(proc)
    assert proc.stderr.strip().startswith("wmr_exp.report: cannot write the report")
    assert not list(tmp_path.rglob("*.tmp"))


def test_wrong_typed_metric_values_are_reported(tmp_path, capsys):
    from wmr_exp.experiment.runner import run
    from wmr_exp.report.load import load_sweep

    d = tmp_path / "s"
    for c in ("paper", "no_adapt"):
        run([f"controller={c}", "sim.duration=0.5", "output.mcap=false"], output_dir=str(d / f"controller={c}"))
    rec_path = d / "controller=paper" / "metrics.json"
    rec = read_json(rec_path)
    rec["iae_pos"] = "not a number"
    rec_path.write_text(json.dumps(rec))
    collect(d)
    assert "controller=paper/metrics.json: iae_pos = 'not a number' is not a number" in capsys.readouterr().err
    df = pd.read_parquet(d / "metrics.parquet")
    df["iae_pos"] = df["iae_pos"].astype(object)
    df.loc[0, "iae_pos"] = "abc"
    df["iae_pos"] = df["iae_pos"].astype(str)
    df.to_parquet(d / "metrics.parquet", index=False)
    problems = load_sweep(d).problems
    assert any("column iae_pos holds" in p["reason"] and "not numbers" in p["reason"] for p in problems)


def test_adhoc_sweeps_resume_in_a_folder_named_after_their_overrides(tmp_path):
    args = ["-m", "controller=paper,no_adapt", "sim.duration=0.5", *BASIC]
    first = subprocess.run([PY, "-m", "wmr_exp", *args], cwd=tmp_path, capture_output=True, text=True,
                           env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=300)
    assert first.returncode == 0, first.stderr
    folders = list((tmp_path / "outputs" / "multirun").iterdir())
    assert [f.name for f in folders] == [adhoc_sweep_name(["controller=paper,no_adapt", "sim.duration=0.5",
                                                           "output.mcap=false"])]
    # the same overrides in another order, with a non-run key: the same folder, every run reused
    again = subprocess.run([PY, "-m", "wmr_exp", "-m", "sim.duration=0.5", "output.mcap=false",
                            "controller=paper,no_adapt", "hydra/launcher=basic", "sweep.report=false"],
                           cwd=tmp_path, capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)},
                           timeout=300)
    assert again.returncode == 0, again.stderr
    assert "all 2 runs finished earlier" in again.stderr and "2 reused" in again.stdout
    assert list((tmp_path / "outputs" / "multirun").iterdir()) == folders


def test_a_sweep_whose_run_folder_is_a_file_is_one_line_before_any_run(tmp_path):
    d = tmp_path / "s"
    d.mkdir()
    (d / "seed=1").write_text("not a folder\n")
    res = cli("-m", "seed=0,1", f"hydra.sweep.dir={d}", "sweep.report=false")
    assert res.returncode == 2
    assert res.stderr.startswith("wmr_exp: config error: overrides = 'seed=1 ") and res.stderr.rstrip().endswith(
        f"its run folder {d / 'seed=1'} exists and is not a folder: move it away or run somewhere else"), res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert sorted(p.name for p in d.iterdir()) == ["seed=1"]  # nothing was run


def test_a_single_run_whose_folder_is_a_file_is_one_line(tmp_path):
    """hydra.run.dir naming an existing file: bad input, as a sweep's run folder that is a file:
    one line naming the key, exit 2, the file untouched (Hydra itself would raise
    FileExistsError with a traceback)."""
    blocker = tmp_path / "taken"
    blocker.write_text("not a folder\n")
    res = cli("sim.duration=1", f"hydra.run.dir={blocker}")
    assert res.returncode == 2
    assert res.stderr.strip() == (f"wmr_exp: config error: hydra.run.dir = '{blocker}': it exists and is not a "
                                  "folder: move it away or run somewhere else"), res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
    assert blocker.read_text() == "not a folder\n"



def test_a_command_exits_with_its_code_and_its_output_complete(tmp_path):
    """python -m wmr_exp ends without the interpreter's teardown when no child is left: the exit
    code, the one-line outcome and the run folder are all there."""
    res = cli("sim.duration=1", f"hydra.run.dir={tmp_path / 'run'}")
    assert res.returncode == 0 and res.stdout.strip().startswith("wmr_exp: ok in")
    assert read_json(tmp_path / "run" / "metrics.json")["status"] == "ok"
    res = cli("sim.duration=-1")
    assert res.returncode == 2 and "sim.duration" in res.stderr


# ---------------------------------------------------------------- issue 19: faults

COLLECT = "import sys\nfrom wmr_exp.experiment.sweep.collect import main\n"


def _full_disk_collect(d: Path, patch: str) -> subprocess.CompletedProcess:
    """``python -m wmr_exp.experiment.sweep.collect d --full`` after ``patch`` made a write fail (ENOSPC)."""
    code = "import errno, sys\n" + textwrap.dedent(patch) + COLLECT + "sys.exit(main(sys.argv[1:]))\n"
    return subprocess.run([PY, "-c", code, str(d), "--full"], cwd=ROOT, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("where", ["metrics.parquet", "journal"])
def test_collect_on_a_full_disk_is_one_line_and_leaves_no_temporary_file(tmp_path, where):
    d = tmp_path / "s"
    cli("-m", "controller=paper,no_adapt", "sim.duration=0.5", f"hydra.sweep.dir={d}", *BASIC, check=True)
    (d / "metrics.parquet").unlink()
    patch = {
        "metrics.parquet": """
            import pandas as pd
            def full(self, path, **kw):
                open(path, "wb").write(b"PAR1 half")
                raise OSError(errno.ENOSPC, "No space left on device")
            pd.DataFrame.to_parquet = full
        """,
        "journal": """
            import wmr_exp.experiment.io.run_files as rf
            def full(path, data):
                with rf.atomic_target(path) as tmp:
                    open(tmp, "wb").write(data[:10])
                    raise OSError(errno.ENOSPC, "No space left on device")
            rf.atomic_write_bytes = full
        """}[where]
    proc = _full_disk_collect(d, patch)
    assert proc.returncode == 1, proc.stderr
    _no_traceback(proc)
    assert proc.stderr.strip() == (f"wmr_exp.experiment.sweep.collect: cannot write in {d} (No space left on "
                                   "device); no file is left half-written")
    assert not [p for p in d.rglob("*") if p.name.endswith(".tmp")]
    assert (d / "metrics.parquet").exists() == (where == "journal")


@pytest.mark.slow
@needs_unshare
def test_collect_on_a_real_full_disk(tmp_path):
    d = tmp_path / "s"
    cli("-m", "controller=paper,no_adapt", "sim.duration=0.5", f"hydra.sweep.dir={d}", *BASIC, check=True)
    (d / "metrics.parquet").unlink()
    script = (f"mkdir -p {tmp_path}/full && mount -t tmpfs -o size=2m tmpfs {tmp_path}/full && cp -a {d} "
              f"{tmp_path}/full/s && (head -c 3m /dev/zero > {tmp_path}/full/filler || true) && cd {ROOT} && "
              f"{PY} -m wmr_exp.experiment.sweep.collect {tmp_path}/full/s --full; echo rc=$?; "
              f"find {tmp_path}/full -name '*.tmp' | wc -l")
    proc = subprocess.run(["unshare", "-rm", "sh", "-c", script], capture_output=True, text=True, timeout=120)
    _no_traceback(proc)
    assert "No space left on device" in proc.stderr and "rc=1" in proc.stdout, proc.stdout + proc.stderr
    assert proc.stdout.strip().splitlines()[-1] == "0"  # no temporary file left behind


def _flip(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0xFF  # the footer (the last bytes) stays valid
    path.write_bytes(bytes(data))


DAMAGES = {"paper": "flipped series", "kanayama_only": "truncated mcap", "classic_smc": "edited provenance",
           "super_twisting": "no checksums"}  # no_adapt's run is left intact


def test_a_reused_run_is_checked_against_the_checksums_written_with_it(tmp_path):
    """issue 19: a timeseries.parquet with flipped bytes but a valid footer was reused. One sweep,
    a run damaged a way each (and one intact), re-run once: only the intact run is reused, every
    damaged one is redone bit for bit."""
    d = tmp_path / "s"
    args = ["-m", f"controller=no_adapt,{','.join(DAMAGES)}", "sim.duration=1", f"hydra.sweep.dir={d}",
            "hydra/launcher=basic", "sweep.report=false"]
    cli(*args, check=True)
    original = {}
    for controller, damage in DAMAGES.items():
        rd = d / f"controller={controller},sim.duration=1"
        original[controller] = (rd / "timeseries.parquet").read_bytes()
        assert set(read_json(rd / "checksums.json")) == {"timeseries.parquet", "run.mcap", "foxglove_layout.json",
                                                         "provenance.json", "config.yaml"}
        if damage == "flipped series":
            _flip(rd / "timeseries.parquet")
            assert (rd / "timeseries.parquet").read_bytes()[-4:] == b"PAR1"
        elif damage == "truncated mcap":
            (rd / "run.mcap").write_bytes((rd / "run.mcap").read_bytes()[:-100])
        elif damage == "edited provenance":
            text = (rd / "provenance.json").read_text()
            assert '"seed": "0"' in text
            (rd / "provenance.json").write_text(text.replace('"seed": "0"', '"seed": "1"'))
        else:
            (rd / "checksums.json").unlink()
    again = cli(*args, check=True)
    assert "1 reused" in again.stdout, again.stdout
    for controller, damage in DAMAGES.items():  # redone, bit for bit
        rd = d / f"controller={controller},sim.duration=1"
        assert (rd / "timeseries.parquet").read_bytes() == original[controller], damage
