"""Pipelines: a small study run twice does nothing the second time; a removed product is remade alone;
the shipped pipeline files are valid; mistakes in a pipeline file are reported."""

from __future__ import annotations

import importlib.util
import os
import zipfile
from pathlib import Path

import pytest

from wmr_exp.pipeline import PipelineError, load, main

REPO = Path(__file__).resolve().parent.parent
HAVE_REPORT = importlib.util.find_spec("wmr_exp.report") is not None
TINY = """
name: tiny
steps:
  - sweep: paper
    overrides: [sim.duration=1, hydra/launcher=basic]
{report}
  - archive: {{sweeps: [paper], output: archives/tiny.zip, mcap: false}}
""".format(report="  - report: [paper]" if HAVE_REPORT else "")


def _snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): (p.stat().st_mtime_ns, p.stat().st_size)
            for p in root.rglob("*") if p.is_file()}


def _steps(out: str) -> dict:
    """step label -> result, from the final summary table."""
    lines = out.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("step ")) + 2
    rows = {}
    for line in lines[start:]:
        if not line.strip():
            break
        cells = [c for c in line.split("  ") if c.strip()]
        rows[cells[0].strip()] = cells[1].strip()
    return rows


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    base = tmp_path_factory.mktemp("pipeline")
    spec = base / "tiny.yaml"
    spec.write_text(TINY)
    return spec, base / "outputs"


@pytest.mark.xdist_group("pipeline-study")
def test_pipeline_twice_does_nothing_the_second_time(study, capfd):
    spec, outputs = study
    assert main(["--file", str(spec), "--outputs", str(outputs)]) == 0
    first = capfd.readouterr().out
    steps = _steps(first)
    assert steps["sweep paper"] == "ran" and steps["archive tiny.zip"] == "ran"
    assert (outputs / "sweeps/paper/metrics.parquet").is_file()
    assert (outputs / "archives/tiny.zip").is_file()
    assert (outputs / "pipelines/tiny/state.json").is_file()
    if HAVE_REPORT:
        assert steps["report paper"] == "ran" and (outputs / "sweeps/paper/report.html").is_file()
    names = zipfile.ZipFile(outputs / "archives/tiny.zip").namelist()
    assert not any(n.endswith("run.mcap") for n in names)

    before = _snapshot(outputs)
    assert main(["--file", str(spec), "--outputs", str(outputs)]) == 0
    second = capfd.readouterr().out
    assert set(_steps(second).values()) == {"reused"}, second
    assert "$ python -m wmr_exp" not in second  # no sweep command ran
    assert _snapshot(outputs) == before  # nothing created, nothing touched


@pytest.mark.xdist_group("pipeline-study")
def test_a_removed_product_is_remade_alone(study, capfd):
    spec, outputs = study
    if not (outputs / "archives/tiny.zip").exists():
        assert main(["--file", str(spec), "--outputs", str(outputs)]) == 0
    os.remove(outputs / "archives/tiny.zip")
    capfd.readouterr()
    assert main(["--file", str(spec), "--outputs", str(outputs)]) == 0
    steps = _steps(capfd.readouterr().out)
    assert steps.pop("archive tiny.zip") == "ran"
    assert set(steps.values()) == {"reused"}
    assert (outputs / "archives/tiny.zip").is_file()


@pytest.mark.xdist_group("pipeline-study")
def test_dry_run_writes_nothing(study, tmp_path, capfd):
    spec, _ = study
    assert main(["--file", str(spec), "--outputs", str(tmp_path / "fresh"), "--dry-run"]) == 0
    out = capfd.readouterr().out
    assert "would run" in out and "+sweep=paper" in out
    assert not (tmp_path / "fresh").exists()


def test_shipped_pipelines_are_valid():
    paper = load(REPO / "pipelines/paper.yaml")
    assert [s.label for s in paper.steps if s.kind == "sweep"] == ["sweep paper", "sweep ablation",
                                                                   "sweep disturbance"]
    assert {s.sweep_id for s in paper.steps if s.kind == "report"} == {"paper", "ablation", "disturbance"}
    (arch,) = [s for s in paper.steps if s.kind == "archive"]
    assert arch.sweeps == ["paper", "ablation", "disturbance"] and not arch.mcap
    full = load(REPO / "pipelines/full.yaml")
    shipped = sorted(p.stem for p in (REPO / "conf/sweep").glob("*.yaml"))
    assert sorted(s.sweep for s in full.steps if s.kind == "sweep") == shipped


@pytest.mark.slow
def test_grids_of_other_shapes_fill_one_folder_and_are_reused(tmp_path, capfd):
    """A sweep step with grids: one multirun a grid into its one folder, whose metrics.parquet
    holds their union (4 + 1 runs); the step is reused on the second run."""
    import pandas as pd

    spec = tmp_path / "union.yaml"
    spec.write_text("name: union\nsteps:\n  - sweep: paper\n    overrides: [sim.duration=0.5, output.mcap=false, "
                    "sweep.report=false]\n    grids: [[], [controller=no_adapt, disturbance=step]]\n")
    out = tmp_path / "o"
    assert main(["--file", str(spec), "--outputs", str(out)]) == 0
    first = capfd.readouterr().out
    assert _steps(first) == {"sweep paper": "ran"} and first.count("$ python -m wmr_exp +sweep=paper") == 2
    df = pd.read_parquet(out / "sweeps/paper/metrics.parquet")
    assert sorted(zip(df["controller_name"], df["disturbance"])) == [
        ("no_adapt", "step"), ("paper", "none"), ("paper", "sinusoidal"), ("paper_deadzone", "none"),
        ("paper_deadzone", "sinusoidal")]
    assert main(["--file", str(spec), "--outputs", str(out)]) == 0
    assert _steps(capfd.readouterr().out) == {"sweep paper": "reused"}
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps: [{sweep: paper, grids: [[hydra.sweep.dir=/x]]}]")
    with pytest.raises(PipelineError, match=r"grids\[0\]: the pipeline sets hydra.sweep.dir"):
        load(bad)


@pytest.mark.parametrize("text, message", [
    ("steps: [{sweep: nosuch}]", "no sweep 'nosuch'"),
    ("steps: [{sweep: paper}, {report: [other]}]", "no earlier sweep step"),
    ("steps: [{sweep: paper, overrides: [hydra.sweep.dir=/x]}]", "sets hydra.sweep.dir"),
    ("steps: [{sweep: paper, report: [paper]}]", "exactly one of"),
    ("steps: [{archive: {sweeps: [paper], compress: 9}}]", "unknown archive keys"),
    ("name: x", "needs a 'steps:' list"),
])
def test_mistakes_are_named(tmp_path, text, message, capsys):
    spec = tmp_path / "bad.yaml"
    spec.write_text(text)
    with pytest.raises(PipelineError, match=message):
        load(spec)
    assert main(["--file", str(spec), "--outputs", str(tmp_path / "o")]) == 2
    assert message.split("'")[0] in capsys.readouterr().err


def test_a_failing_sweep_stops_the_pipeline(tmp_path, capfd):
    spec = tmp_path / "bad_sweep.yaml"
    spec.write_text("name: bad\nsteps:\n  - sweep: paper\n    overrides: [plant.m=-1, hydra/launcher=basic]\n"
                    "  - archive: {sweeps: [paper], output: archives/bad.zip}\n")
    assert main(["--file", str(spec), "--outputs", str(tmp_path / "o")]) == 1
    captured = capfd.readouterr()
    steps = _steps(captured.out)
    assert steps == {"sweep paper": "FAILED", "archive bad.zip": "skipped"}
    assert "plant.m" in captured.err  # the sweep's own one-line config error
    assert not (tmp_path / "o/archives/bad.zip").exists()
