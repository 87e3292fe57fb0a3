"""A controller of one's own, from a package outside wmr_exp (README, "Add your own controller").

The worked example ``examples/my_controller`` (a power-rate reaching law, Gao & Hung 1993) is
installed with pip into a folder of its own, like a user's package, and run through
``python -m wmr_exp`` from outside the repository: one run (checked against the closed-loop
recursion of its surface and its finite reaching time), a multirun with the joblib launcher
and its report, and an archive that re-runs where the package is not installed (with
--run-archived-code: --verify runs no code from an archive otherwise). A loop that
Numba cannot compile, or a module that does not import, stops the command before any run
with one line; an edit to the loop's source changes the run identity.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
EXAMPLE = REPO / "examples" / "my_controller"
DT = 1e-3
LAM, K, ALPHA = 5.0, 2.0, 0.5  # my_controller.power_rate.PowerRate defaults


def python(args, cwd, pythonpath=None, timeout=600):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    if pythonpath:
        env["PYTHONPATH"] = os.pathsep.join(map(str, pythonpath))
    return subprocess.run([sys.executable, *map(str, args)], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def ok(proc):
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """examples/my_controller installed by pip (with its entry point) into a folder of its own."""
    base = tmp_path_factory.mktemp("own")
    src = base / "src"
    shutil.copytree(EXAMPLE, src, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    target = base / "site"
    ok(python(["-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", target, src], cwd=base))
    assert (target / "my_controller" / "power_rate.py").is_file()
    assert "wmr_exp.controllers" in next(target.glob("my_controller-*.dist-info")).joinpath("entry_points.txt").read_text()
    return target


@pytest.fixture()
def outside(tmp_path) -> Path:
    """A working folder outside the repository."""
    d = tmp_path / "work"
    d.mkdir()
    return d


@pytest.mark.xdist_group("own-site")
def test_own_loop_runs_from_outside_the_package(site, outside):
    run_dir = outside / "run"
    ok(python(["-m", "wmr_exp", "controller=power_rate", "sim.duration=4", "output.series_dtype=float64",
               f"hydra.run.dir={run_dir}"], cwd=outside, pythonpath=[site]))
    metrics = json.loads((run_dir / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["controller_name"] == "power_rate"
    inner = yaml.safe_load((run_dir / "config.yaml").read_text())["controller"]["inner"]
    assert inner == {"kind": "power_rate", "module": "my_controller.power_rate", "lam": LAM, "k": K, "alpha": ALPHA}
    prov = json.loads((run_dir / "provenance.json").read_text())
    assert prov["loop_inner"].startswith("power_rate (my_controller.power_rate, sha256 ")
    ts = pd.read_parquet(run_dir / "timeseries.parquet")
    t = ts["t"].to_numpy()
    for s_name, c_name, dc_name in (("s_1", "v_c", "dv_c"), ("s_2", "omega_c", "domega_c")):
        s, mc, dmc = (ts[c].to_numpy() for c in (s_name, c_name, dc_name))
        # nominal plant, torque held: s_{k+1} = s_k + (mu_c,k+1 - mu_c,k) - dt mu_c'_k - dt K |s_k|^alpha sgn(s_k)
        pred = s[:-1] + np.diff(mc) - DT * dmc[:-1] - DT * K * np.abs(s[:-1]) ** ALPHA * np.sign(s[:-1])
        assert np.abs(pred - s[1:]).max() < 1e-12 * max(1.0, np.abs(s).max()), s_name
        # s' = -K |s|^alpha sgn(s) reaches 0 at T = |s(0)|^(1 - alpha) / (K (1 - alpha)); sampled,
        # s then stays in a band of order (K dt)^(1 / (1 - alpha)) = 4e-6. The sampled mu_c adds
        # (mu_c,k+1 - mu_c,k - dt mu_c'_k) ~ dt^2 mu_c'' / 2 a step, which shifts T by a few %
        t_reach = abs(s[0]) ** (1 - ALPHA) / (K * (1 - ALPHA))
        outside_band = np.nonzero(np.abs(s) > 1e-5)[0]
        assert abs(t[outside_band[-1] + 1] - t_reach) < 0.1 * t_reach, s_name
    # the loop's own signals (signals=): the reaching time left from each sample's s
    for s_name, sig in (("s_1", "t_reach_v"), ("s_2", "t_reach_omega")):
        s = ts[s_name].to_numpy()
        np.testing.assert_allclose(ts[sig], np.abs(s) ** (1 - ALPHA) / (K * (1 - ALPHA)), rtol=1e-12, atol=0)
    from mcap.reader import make_reader

    from wmr_exp.experiment.io.run_files import read_loop_outputs

    with open(run_dir / "run.mcap", "rb") as fh:  # the signals' own topic, read back with the mcap reader
        got = [json.loads(m.data) for _s, _c, m in make_reader(fh).iter_messages(topics=["/loop/inner"])]
    rows = np.searchsorted(t, [m["t"] for m in got])
    assert len(got) == 41 and rows[-1] == len(t) - 1  # 4 s at the default 10 Hz and the last sample
    np.testing.assert_allclose([m["t_reach_v"] for m in got], ts["t_reach_v"].to_numpy()[rows], rtol=1e-9)

    assert read_loop_outputs(run_dir / "timeseries.parquet")["inner"] == {
        "name": "power_rate", "module": "my_controller.power_rate", "columns": ["s_1", "s_2"],
        "signals": [{"name": "t_reach_v", "unit": "s"}, {"name": "t_reach_omega", "unit": "s"}],
        "params": [{"name": "lam", "unit": "1/s", "allowed": "> 0", "default": LAM},
                   {"name": "k", "unit": "m/s^2", "allowed": "> 0", "default": K},
                   {"name": "alpha", "unit": "", "allowed": "(0, 1)", "default": ALPHA}]}


@pytest.mark.xdist_group("own-site")
def test_own_loop_in_a_multirun_its_report_and_an_archive_that_reruns_without_the_package(site, outside):
    sweep = outside / "sweep"
    proc = ok(python(["-m", "wmr_exp", "-m", "controller=classic_smc,power_rate", "controller.inner.k=2,3",
                      "sim.duration=2", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                      f"hydra.sweep.dir={sweep}"], cwd=outside, pythonpath=[site]))
    assert "4 runs: 4 ok" in proc.stdout + proc.stderr
    df = pd.read_parquet(sweep / "metrics.parquet")
    assert sorted(df["controller_name"]) == ["classic_smc", "classic_smc", "power_rate", "power_rate"]
    assert set(df["status"]) == {"ok"}
    own = df[df["controller_name"] == "power_rate"]
    assert own["iae_pos"].nunique() == 2  # k = 2 and k = 3 are different runs
    html = (sweep / "report.html").read_text()
    assert "power_rate" in html
    # the loop's own signals in a per-scenario figure of the report, in their declared unit
    assert "in their declared units: t_reach_v (power_rate); t_reach_omega (power_rate)." in html
    # its gains with the units and allowed values its dataclass declares, and where each value came from
    row = html[html.index("inner: power_rate (my_controller.power_rate)"):]
    row = row[:row.index("</tr>")]
    assert "module" not in row.replace("(my_controller.power_rate)", "")
    assert ('lam (λ) = 5 1/s <span class="allowed">[&gt; 0]</span> <span class="muted">(the default in '
            'my_controller.power_rate)</span>') in row
    assert 'k (K) = 2 m/s^2 <span class="allowed">[&gt; 0]</span> <span class="muted">(swept (controller.inner.k))' \
        in row
    assert 'alpha = 0.5 <span class="allowed">[(0, 1)]</span> <span class="muted">(the default in ' in row

    zip_path = outside / "own.zip"
    ok(python(["-m", "wmr_exp.archive", sweep, "-o", zip_path], cwd=outside, pythonpath=[site]))
    with zipfile.ZipFile(zip_path) as zf:
        names = set(zf.namelist())
        version = json.loads(zf.read("code/version.json"))
    assert "code/loops/my_controller/power_rate.py" in names
    assert set(version["loops"]) == {"my_controller.power_rate"}
    # the loop's installable package: its sources, its presets and a pyproject.toml from its metadata
    pkg = "code/packages/my-controller"
    assert {f"{pkg}/pyproject.toml", f"{pkg}/my_controller/power_rate.py", f"{pkg}/my_controller/__init__.py",
            f"{pkg}/my_controller/conf/controller/power_rate.yaml"} <= names
    record = version["packages"]["my-controller"]
    assert record["entry_points"] == {"power_rate": "my_controller.power_rate"} and record["top"] == "my_controller"
    with zipfile.ZipFile(zip_path) as zf:
        assert zf.read(f"{pkg}/my_controller/conf/controller/power_rate.yaml") == \
            (EXAMPLE / "my_controller" / "conf" / "controller" / "power_rate.yaml").read_bytes()
        readme, citation = zf.read("README.md").decode(), zf.read("CITATION.cff").decode()
    # the README and CITATION name the controllers that are in it, and how to install the package
    assert "4 simulation runs of `classic_smc` (2 runs: outer loop paper, " \
        "inner loop smc), `power_rate` (2 runs: outer loop paper, inner loop power_rate from " \
        "my_controller.power_rate)" in " ".join(readme.split())
    assert ".venv/bin/pip install ./archive/code/packages/my-controller" in readme
    cff = yaml.safe_load(citation)
    assert "inner loop power_rate from my_controller.power_rate" in cff["abstract"]
    assert {"type": "software", "title": "my-controller", "version": "0.1.0"}.items() <= cff["references"][-1].items()
    # where the package is not installed, the archive's copy of its source is code from the
    # archive: not run unless asked for (--run-archived-code), then re-run and matched
    refused = python(["-m", "wmr_exp.archive", "--verify", zip_path, "--jobs", "1"], cwd=outside)
    assert refused.returncode == 1, refused.stdout[-3000:]
    assert refused.stdout.count("is not a loop installed here: --verify runs no code an archive brings") == 2
    check = python(["-m", "wmr_exp.archive", "--verify", zip_path, "--jobs", "1", "--run-archived-code"],
                   cwd=outside)
    assert check.returncode == 0, check.stdout[-3000:] + check.stderr[-2000:]
    assert "MISMATCH" not in check.stdout + check.stderr

    # a stranger installs the package from the archive as its README says, into an environment of
    # its own (a folder here), and verifies: every file checked, the loop's runs re-run, no trust flag
    unpacked, fresh = outside / "archive", outside / "fresh"
    with zipfile.ZipFile(zip_path) as zf:
        zf.extractall(unpacked)
    ok(python(["-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation", "--target", fresh,
               unpacked / pkg], cwd=outside))
    installed = python(["-m", "wmr_exp.archive", "--verify", zip_path, "--jobs", "1"], cwd=outside,
                       pythonpath=[fresh])
    assert installed.returncode == 0, installed.stdout[-3000:] + installed.stderr[-2000:]
    assert re.search(r"files: \d+ checked, 0 FAIL, 0 not verified", installed.stdout), installed.stdout[-3000:]
    assert re.search(r"^verify: OK", installed.stdout, re.M) and "is not a loop installed here" not in installed.stdout
    rows = re.findall(r"controller=power_rate,sim.duration=2 +ok +ok +ok +same +same +0 +exact", installed.stdout)
    assert len(rows) == 2  # the loop's two runs re-run with the installed package, identical
    assert "4 of 4 runs re-run and matched" in installed.stdout
    # a preset of the package edited (and its MANIFEST line with it) is named by --verify
    preset = unpacked / pkg / "my_controller" / "conf" / "controller" / "power_rate.yaml"
    preset.write_text(preset.read_text() + "# edited\n")
    manifest = unpacked / "MANIFEST.sha256"
    digest = hashlib.sha256(preset.read_bytes()).hexdigest()
    manifest.write_text("".join(f"{digest}  {line.split('  ', 1)[1]}" if line.endswith("power_rate.yaml\n")
                                and "code/packages/" in line else line
                                for line in manifest.read_text().splitlines(keepends=True)))
    edited = python(["-m", "wmr_exp.archive", "--verify", unpacked, "--jobs", "1", "--sample", "0"], cwd=outside,
                    pythonpath=[fresh])
    assert edited.returncode == 1
    assert f"FAIL {pkg}/my_controller/conf/controller/power_rate.yaml: its SHA-256 is not the one " \
        "code/version.json records" in edited.stdout, edited.stdout[-3000:]

    # without it, re-running a run's config names the missing module in one line
    cfg = next(p for p in sweep.rglob("config.yaml") if "power_rate" in p.parent.name and ".hydra" not in p.parts)
    code = ("import sys, yaml\nfrom wmr_exp.experiment.runner import execute\nfrom wmr_exp.experiment.config import ConfigError\n"
            "try:\n    execute(yaml.safe_load(open(sys.argv[1])))\nexcept ConfigError as exc:\n"
            "    print(exc, file=sys.stderr); sys.exit(2)\n")
    miss = python(["-c", code, cfg], cwd=outside)
    assert miss.returncode == 2
    assert miss.stderr.strip().splitlines() == [
        "config error: controller.inner.module = 'my_controller.power_rate': cannot import it "
        "(ModuleNotFoundError: No module named 'my_controller'); install the package that provides it "
        "or put it on PYTHONPATH"]


BAD_LOOPS = '''
from dataclasses import dataclass

from wmr_exp.core.controllers import inner_loop, num


@dataclass
class Gains:
    k_p: float = num(10.0, gt=0.0)


def not_compiled(x):  # a plain Python helper: Numba cannot call it
    return x


@inner_loop("bad_attr", Gains)
def step_attr(p, z, u):
    return p.k_q * u.v_e, 0.0, z, ()


@inner_loop("bad_return", Gains)
def step_return(p, z, u):
    return p.k_p * u.v_e, p.k_p * u.omega_e, z


@inner_loop("bad_helper", Gains)
def step_helper(p, z, u):
    return not_compiled(p.k_p * u.v_e), 0.0, z, ()


@inner_loop("bad_fstring", Gains)
def step_fstring(p, z, u):
    label = f"{p.k_p:.3f}"
    return p.k_p * u.v_e, p.k_p * u.omega_e, z, ()


@inner_loop("bad_state", Gains, state=("a", "b"))
def step_state(p, z, u):
    return p.k_p * u.v_e, p.k_p * u.omega_e, (z.a + 1.0,), ()


@inner_loop("bad_columns", Gains, columns=("s_1", "s_2"))
def step_columns(p, z, u):
    return p.k_p * u.v_e, p.k_p * u.omega_e, z, (1.0,)


@inner_loop("bad_torques", Gains)
def step_torques(p, z, u):
    return p.k_p * u.v_e, z, ()


@inner_loop("bad_try", Gains)
def step_try(p, z, u):
    try:
        x = p.k_p * u.v_e
    except ValueError:
        x = 0.0
    return x, x, z, ()


@inner_loop("bad_class", Gains)
def step_class(p, z, u):
    class A:
        pass
    return p.k_p, p.k_p, z, ()


@inner_loop("bad_signals", Gains, columns=("d_hat",), signals=(("a_v", "m/s^2"),))
def step_signals(p, z, u):
    return p.k_p * u.v_e, p.k_p * u.omega_e, z, (0.0,)
'''


BROKEN = [
    ("bad_attr", "bad_loops.step_attr", "Unknown attribute 'k_q'"),
    ("bad_return", "bad_loops.step_return", "it returns (float64, float64, ()): 3 values, where an inner loop "
                                            "returns 4: (tau_1, tau_2, z_next, "),
    ("bad_helper", "bad_loops.step_helper", "Untyped global name 'not_compiled'"),
    ("bad_fstring", "bad_loops.step_fstring", "an f-string with a format spec ({x:.3f}) is not supported"),
    ("bad_state", "bad_loops.step_state", "a state z_next of 1 value, where the loop declares 2 state names (a, b)"),
    ("bad_columns", "bad_loops.step_columns", "1 column value, where the loop declares 2 columns (s_1, s_2)"),
    ("bad_torques", "bad_loops.step_torques", "it returns (float64, (), ()): 3 values, where an inner loop returns 4"),
    ("bad_try", "bad_loops.step_try", "try/except is not supported in a compiled step"),
    ("bad_class", "bad_loops.step_class", "a class defined in a compiled step is not supported"),
    ("bad_signals", "bad_loops.step_signals", "a record of 1 value, where the loop declares 1 column (d_hat) and "
                                              "1 signal (a_v): 2 values, the columns first"),
]


@pytest.mark.parametrize("name, function, reason", BROKEN[:3])
def test_a_loop_numba_cannot_compile_stops_the_command_in_one_line(outside, name, function, reason):
    """Not installed: the module is named in the loop's YAML (``module:``) and found on PYTHONPATH."""
    (outside / "bad_loops.py").write_text(BAD_LOOPS)
    conf = outside / "conf" / "controller" / "inner"
    conf.mkdir(parents=True)
    (conf / f"{name}.yaml").write_text(f"kind: {name}\nmodule: bad_loops\n")
    sweep = outside / "sweep"
    for mode in ([], ["-m", f"hydra.sweep.dir={sweep}"]):
        proc = python(["-m", "wmr_exp", *mode, f"hydra.searchpath=[file://{outside / 'conf'}]",
                       f"controller/inner={name}", "+controller.inner.k_p=5", f"hydra.run.dir={outside / 'run'}"],
                      cwd=outside, pythonpath=[outside])
        assert proc.returncode == 2, proc.stderr[-2000:]
        lines = proc.stderr.strip().splitlines()
        assert len(lines) == 1, lines
        assert lines[0].startswith(f"wmr_exp: config error: controller.inner = '{name}': Numba cannot compile "
                                   f"{function}: "), lines[0]
        assert reason in lines[0]
        assert not (outside / "run").exists() and not sweep.exists()  # nothing ran


@pytest.mark.parametrize("name, function, reason", BROKEN)
def test_every_compile_mistake_is_one_line_naming_the_function(tmp_path, monkeypatch, capsys, name, function, reason):
    """The up-front check of ``python -m wmr_exp`` in process (the command's path, fast): exit 2,
    one line naming the loop, its function and what Numba or the declaration says."""
    from wmr_exp.cli import prevalidate
    from wmr_exp.core.controllers import registry

    (tmp_path / "bad_loops.py").write_text(BAD_LOOPS)
    monkeypatch.syspath_prepend(str(tmp_path))
    conf = tmp_path / "conf" / "controller" / "inner"
    conf.mkdir(parents=True)
    (conf / f"{name}.yaml").write_text(f"kind: {name}\nmodule: bad_loops\n")
    sys.modules.pop("bad_loops", None)   # imported afresh (its loops registered) by this case
    try:
        with registry.restored():        # and forgotten after: this worker's later tests do not see them
            code, _ = prevalidate([f"hydra.searchpath=[file://{tmp_path / 'conf'}]", f"controller/inner={name}",
                                   "+controller.inner.k_p=5", "sim.duration=0.01"])
    finally:
        sys.modules.pop("bad_loops", None)
    assert name not in registry.available("inner")
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(lines) == 1, lines
    assert lines[0].startswith(f"wmr_exp: config error: controller.inner = '{name}': Numba cannot compile "
                               f"{function}: "), lines[0]
    assert reason in lines[0], lines[0]


def test_a_module_that_does_not_import_is_named_in_one_line(outside):
    proc = python(["-m", "wmr_exp", "controller.inner.kind=mine", "+controller.inner.module=no_such_pkg.loop"],
                  cwd=outside)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "wmr_exp: config error: controller.inner.module = 'no_such_pkg.loop': cannot import it "
        "(ModuleNotFoundError: No module named 'no_such_pkg'); install the package that provides it or put "
        "it on PYTHONPATH"]


@pytest.mark.xdist_group("own-site")
def test_an_edit_to_the_loop_changes_the_run_identity_not_the_package_hash(site, tmp_path):
    copy = tmp_path / "site"
    shutil.copytree(site, copy)
    code = ("from wmr_exp.experiment.compose import compose_plain\nfrom wmr_exp.experiment.identity import code_hash, run_id\n"
            "print(run_id(compose_plain(['controller=power_rate'])), code_hash())")
    before = ok(python(["-c", code], cwd=tmp_path, pythonpath=[copy])).stdout.split()
    loop = copy / "my_controller" / "power_rate.py"
    loop.write_text(loop.read_text().replace("return k * abs(s) ** alpha * sign(s)",
                                             "return 1.01 * k * abs(s) ** alpha * sign(s)"))
    after = ok(python(["-c", code], cwd=tmp_path, pythonpath=[copy])).stdout.split()
    assert before[0] != after[0] and before[1] == after[1]
