"""Every user mistake in a config stops the run at once with one ConfigError line naming
the key, the value and what is allowed (wmr_exp.experiment.config), both through ``run()`` and
through the command line (exit code 2, one line on stderr, no traceback, no run folder).

The CLI cases are few (each call starts a Python process, ~2 s) and are launched
concurrently; the full list goes through ``run()``, which is fast.
"""

import subprocess
import sys
from pathlib import Path

import pytest

from wmr_exp.experiment.runner import run
from wmr_exp.experiment.config import ConfigError

# name -> (overrides, key, value as printed, substrings of "what is allowed")
# "{csv:NAME}" in an override is replaced by the path of a CSV file written by the test.
CASES = {
    "m_negative": (["plant.m=-1"], "plant.m", "-1", ["> 0"]),
    "I_zero": (["plant.I=0"], "plant.I", "0", ["> 0"]),
    "r_zero": (["plant.r=0"], "plant.r", "0", ["> 0"]),
    "dt_zero": (["sim.dt=0"], "sim.dt", "0", ["> 0"]),
    "dt_negative": (["sim.dt=-1"], "sim.dt", "-1", ["> 0"]),
    "duration_below_dt": (["sim.duration=0.0001"], "sim.duration", "0.0001", [">=", "sim.dt"]),
    "dt_nan": (["sim.dt=nan"], "sim.dt", "nan", ["finite"]),
    "dt_text": (["sim.dt=abc"], "sim.dt", "abc", ["number"]),
    "unknown_key": (["sim.foo=1"], "sim.foo", "1", ["unknown key", "dt", "duration"]),
    "added_unknown_key": (["+sim.foo=1"], "sim.foo", "1", ["unknown key", "dt", "duration"]),
    "unknown_controller": (["controller=foo"], "controller", "foo",
                           ["paper", "paper_deadzone", "no_adapt", "kanayama_only", "classic_smc"]),
    "unknown_inner": (["controller/inner=foo"], "controller/inner", "foo", ["asmc", "ideal", "smc", "velocity"]),
    "unknown_trajectory": (["trajectory=foo"], "trajectory", "foo", ["circle", "csv", "line"]),
    "beta1_zero": (["controller.inner.beta1=0"], "controller.inner.beta1", "0", ["> 0"]),
    "sigma1_negative": (["controller.inner.sigma1=-1"], "controller.inner.sigma1", "-1", ["> 0"]),
    "k1_zero": (["controller.outer.k1=0"], "controller.outer.k1", "0", ["> 0"]),
    "adaptation_unknown": (["controller.inner.adaptation=weird"], "controller.inner.adaptation", "weird",
                           ["plain", "deadzone", "frozen"]),
    "mu_c_dot_unknown": (["sim.mu_c_dot=forward"], "sim.mu_c_dot", "forward", ["exact", "backward"]),
    "csv_no_path": (["trajectory=csv"], "trajectory.path", "???", ["required"]),
    "csv_missing_file": (["trajectory=csv", "trajectory.path={csv:missing}"], "trajectory.path",
                         "{csv:missing}", ["not found"]),
    "csv_too_few_rows": (["trajectory=csv", "trajectory.path={csv:short}"], "trajectory.path",
                         "{csv:short}", ["at least 6"]),
    "csv_no_y": (["trajectory=csv", "trajectory.path={csv:noy}"], "trajectory.path", "{csv:noy}",
                 ["'y' missing"]),
    "seed_negative": (["seed=-1"], "seed", "-1", [">= 0"]),
    "seed_fraction": (["seed=1.5"], "seed", "1.5", ["whole number"]),
    "unknown_disturbance": (["disturbance=nope"], "disturbance", "nope",
                            ["constant", "random", "measurement_noise", "param_mismatch"]),
    "disturbance_param": (["disturbance=random", "disturbance.random.std_F=-1"], "disturbance.random.std_F",
                          "-1", [">= 0"]),
    "q0_short": (["plant.q0=[1,2]"], "plant.q0", "[1, 2]", ["list of 3 numbers"]),
    "q0_nan": (["plant.q0=[1,2,nan]"], "plant.q0[2]", "nan", ["finite"]),
    # the metrics and scenario sections (issue 10)
    "t_transient_negative": (["metrics.t_transient=-1"], "metrics.t_transient", "-1", [">= 0"]),
    "hf_cutoff_above_nyquist": (["metrics.hf_cutoff_hz=600"], "metrics.hf_cutoff_hz", "600",
                                ["< 500 Hz", "Nyquist", "sim.dt"]),
    "lost_pos_zero": (["metrics.lost_pos=0"], "metrics.lost_pos", "0", ["> 0"]),
    "metrics_unknown_key": (["metrics.foo=1"], "metrics.foo", "1", ["unknown key", "t_transient"]),
    "scale_zero": (["scenario.scale=0"], "scenario.scale", "0", ["> 0"]),
    "ic_heading_too_wide": (["scenario.ic_heading=4"], "scenario.ic_heading", "4", ["<= 3.14159"]),
    "randomize_not_bool": (["scenario.randomize=3"], "scenario.randomize", "3", ["true or false"]),
    "unknown_scenario": (["scenario=foo"], "scenario", "foo", ["fixed", "drawn", "drawn_wide"]),
    "range_inverted": (["disturbance=step", "disturbance.step.ranges.F=[5,1]"], "disturbance.step.ranges.F",
                       "[5, 1]", ["low <= high"]),
    "range_unknown_param": (["disturbance=step", "+disturbance.step.ranges.w=[0,1]"], "disturbance.step.ranges.w",
                            "[0, 1]", ["allowed: t0, F, T"]),
    # Hydra's own groups list their options from Hydra and its plugins too
    "unknown_launcher": (["hydra/launcher=foo"], "hydra/launcher", "foo",
                         ["basic", "joblib", "submitit_local", "submitit_slurm", "slurm"]),
    "unknown_sweeper": (["hydra/sweeper=foo"], "hydra/sweeper", "foo", ["basic", "wmr_exp"]),
}

CLI_CASES = ["m_negative", "unknown_key", "unknown_controller", "csv_missing_file", "unknown_launcher"]
CLI_PARALLEL = 2  # processes at a time (the suite targets 2 cores)


def write_csvs(folder: Path) -> dict:
    """The CSV inputs: 'short' has 3 rows (6 needed), 'noy' lacks column y."""
    short = folder / "short.csv"
    short.write_text("t,x,y\n0,0,0\n1,1,0\n2,2,0\n")
    noy = folder / "noy.csv"
    noy.write_text("t,x,z\n" + "".join(f"{i},{i},0\n" for i in range(8)))
    return {"short": short, "noy": noy, "missing": folder / "missing.csv"}


def fill(text: str, csvs: dict) -> str:
    for name, path in csvs.items():
        text = text.replace("{csv:%s}" % name, str(path))
    return text


def check_message(msg: str, key: str, value: str, allowed: list):
    assert len(msg.strip().splitlines()) == 1, msg
    assert "config error" in msg
    assert f"{key} = " in msg, msg
    assert value in msg, msg
    for word in allowed:
        assert word in msg, (word, msg)
    assert "Traceback" not in msg


# ------------------------------------------------------------------ through run()
@pytest.mark.parametrize("name", sorted(CASES))
def test_run_rejects_bad_config(name, tmp_path):
    csvs = write_csvs(tmp_path)
    overrides, key, value, allowed = CASES[name]
    out = tmp_path / "out"
    with pytest.raises(ConfigError) as info:
        run([fill(o, csvs) for o in overrides], output_dir=str(out))
    check_message(str(info.value), key, fill(value, csvs), allowed)
    assert info.value.key == key
    assert not out.exists()


# Mistakes that once escaped validation: an integer field given nan/inf, and a
# random-disturbance cutoff at or above the dt/2 grid's Nyquist rate (1/dt = 1000 Hz).
@pytest.mark.parametrize("overrides, key", [
    (["disturbance=random", "disturbance.random.order=nan"], "disturbance.random.order"),
    (["disturbance=random", "disturbance.random.order=inf"], "disturbance.random.order"),
    (["disturbance=random", "disturbance.random.cutoff_hz=1000"], "disturbance.random.cutoff_hz"),
])
def test_run_rejects_nonfinite_int_and_cutoff(overrides, key):
    with pytest.raises(ConfigError) as info:
        run(overrides + ["sim.duration=1"])
    assert info.value.key == key


# ------------------------------------------------------------------ through the CLI
@pytest.fixture(scope="module")
def cli_results(tmp_path_factory):
    """Run the CLI cases, CLI_PARALLEL at a time; return name -> (returncode, stderr, cwd, run_dir, inputs)."""
    jobs = []
    for name in CLI_CASES:
        cwd = tmp_path_factory.mktemp(name)
        csvs = write_csvs(cwd)
        # relative CSV paths are taken from the directory the command runs in
        csvs = {k: Path(p.name) for k, p in csvs.items()}
        run_dir = cwd / "run"
        overrides = [fill(o, csvs) for o in CASES[name][0]]
        jobs.append((name, [sys.executable, "-m", "wmr_exp", *overrides, f"hydra.run.dir={run_dir}"],
                     cwd, run_dir, csvs))
    results = {}
    for i in range(0, len(jobs), CLI_PARALLEL):
        batch = [(job, subprocess.Popen(job[1], cwd=job[2], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True)) for job in jobs[i:i + CLI_PARALLEL]]
        for (name, _, cwd, run_dir, csvs), proc in batch:
            _, err = proc.communicate(timeout=120)
            results[name] = (proc.returncode, err, cwd, run_dir, csvs)
    return results


@pytest.mark.xdist_group("cli-results")
@pytest.mark.parametrize("name", CLI_CASES)
def test_cli_rejects_bad_config(name, cli_results):
    code, err, cwd, run_dir, csvs = cli_results[name]
    _, key, value, allowed = CASES[name]
    assert code == 2, err
    assert "Traceback" not in err
    check_message(err, key, fill(value, csvs), allowed)
    # nothing was written: no run folder, no Hydra outputs/ in the working directory
    assert not run_dir.exists()
    assert sorted(p.name for p in cwd.iterdir()) == ["noy.csv", "short.csv"]


def test_cli_conflicting_hydra_flags_give_one_line(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "wmr_exp", "-m", "seed=0,1", "--cfg", "job"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "wmr_exp: Only one of --run, --multirun, --cfg, --info and --shell_completion can be specified"]
    assert list(tmp_path.iterdir()) == []
