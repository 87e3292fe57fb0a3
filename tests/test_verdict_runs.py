"""The verdicts' extra runs (wmr_exp.report.verdict_runs): run by the experiment layer's command line
into the sweep's hidden .verdicts/ folder when the sweep asks, reused when fresh, invisible to the
sweep's own run collection, and read into page 1's paper's-setup column."""

from __future__ import annotations

import re

import pytest

from report_util import make_sweep
from wmr_exp.experiment.sweep.collect import run_folders
from wmr_exp.report import render_report
from wmr_exp.report import verdict_runs as V

TINY = {"paper_setup": ["controller=paper,no_adapt", "disturbance=none", "scenario=fixed", "sim.duration=6"],
        "loops_dt": ["controller=paper", "controller/inner=asmc,ideal", "sim.dt=0.002,0.001", "disturbance=none",
                     "scenario=fixed", "sim.duration=6"]}


@pytest.mark.slow
def test_companions_are_run_once_kept_apart_and_shown(tmp_path, monkeypatch):
    monkeypatch.setattr(V, "grids", lambda horizon: TINY)
    d = make_sweep(tmp_path / "s", "controller=paper,no_adapt", "disturbance=none,random", "seed=0,1,2",
                   "sim.duration=6", "report.verdict_runs=true")
    out = render_report(d, pdf=False)
    for name in TINY:
        assert (d / V.FOLDER / name / "metrics.parquet").is_file(), name
    # the sweep's own collection never sees them
    assert not [r for r in run_folders(d) if r.startswith(V.FOLDER)]
    html = out["html"].read_text()
    setup = dict(re.findall(r'<tr data-claim="([^"]+)" data-verdict="[^"]+" data-setup="([^"]+)">', html))
    assert setup and all(v != "not run" for v in setup.values()), setup
    assert "(15) with the ideal inner loop" in html      # Theorem 2 on the paper's setup, on the loop it is about
    assert "sampled-data" in html or "dt = 2 / 1 ms" in html or "not a matter of the control period" in html \
        or "diverges" not in html
    # fresh: a second render runs nothing again
    assert not any(V.stale(d, name) for name in TINY)
    stamps = {name: (d / V.FOLDER / name / "metrics.parquet").stat().st_mtime_ns for name in TINY}
    render_report(d, pdf=False)
    assert stamps == {name: (d / V.FOLDER / name / "metrics.parquet").stat().st_mtime_ns for name in TINY}


def test_nothing_runs_unless_the_sweep_asks(tmp_path):
    launch = V.start(tmp_path, 60.0, wanted=False)
    assert not launch.procs and launch.wait() == []
    assert V.stale(tmp_path, "paper_setup")   # missing counts as stale
