"""The report on a hostile sweep folder (issue 19, points 2-3): a real sweep's folder with a FIFO
as one run's config.yaml and another's provenance.json, a symbolic-link provenance.json to a
file outside, an alias-bomb config.yaml, and metrics.parquet rows whose run_dir is absolute or
'../'. The report finishes in a child within its time limit, reads nothing outside the sweep,
and lists each file as a problem."""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys

import pandas as pd
import pytest
from test_report import _sweep3, shared
from test_untrusted import ALIAS_BOMB

SECRET = "H19-SECRET-PROVENANCE"


@pytest.mark.xdist_group("s3")  # the shared sweep of tests/test_report.py
def test_the_report_on_a_hostile_sweep_folder(tmp_path_factory, tmp_path):
    src = shared(tmp_path_factory, "s3", _sweep3)
    sweep = tmp_path / "sweep"
    shutil.copytree(src, sweep, ignore=shutil.ignore_patterns("report*", "figures", "tables"))
    victim = tmp_path / "victim"
    victim.mkdir()
    (victim / "provenance.json").write_text(f'{{"git_commit": "{SECRET}"}}')
    (victim / "config.yaml").write_text(f"sweep: {{name: {SECRET}}}\n")
    df = pd.read_parquet(sweep / "metrics.parquet")
    runs = list(df["run_dir"])
    fifo, linked, bomb = runs[0], runs[1], runs[2]
    (sweep / fifo / "config.yaml").unlink()
    os.mkfifo(sweep / fifo / "config.yaml")
    (sweep / fifo / "provenance.json").unlink()
    os.mkfifo(sweep / fifo / "provenance.json")
    (sweep / linked / "provenance.json").unlink()
    (sweep / linked / "provenance.json").symlink_to(victim / "provenance.json")
    (sweep / bomb / "config.yaml").write_bytes(ALIAS_BOMB)
    df.loc[3, "run_dir"] = str(victim)
    df.loc[4, "run_dir"] = "../victim"
    df.to_parquet(sweep / "metrics.parquet", index=False)

    def limit():  # a bomb parsed would take GBs; the report needs far less
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))

    proc = subprocess.run([sys.executable, "-m", "wmr_exp.report", str(sweep), "--no-pdf"], capture_output=True,
                          text=True, timeout=300, preexec_fn=limit)
    assert proc.returncode == 0, proc.stderr[-3000:]
    html = (sweep / "report.html").read_text()
    assert SECRET not in html and SECRET not in proc.stdout + proc.stderr
    for name in (f"{fifo}/provenance.json", f"{linked}/provenance.json",
                 f"{str(victim)}/timeseries.parquet", "../victim/timeseries.parquet"):
        assert name in html, f"{name} is not listed as a problem"
    assert "a FIFO (not read)" in html and "a symbolic link (not followed)" in html


def test_a_sweep_of_1200_controllers_is_refused_in_one_line(tmp_path):
    """More controllers than a report compares: exit 2, one line naming the count and the limit,
    before any series is read (the folder has none)."""
    from wmr_exp.report.load import MAX_CONTROLLERS

    n = 1200
    rows = [{"run_dir": f"controller=c{i},seed={s}", "controller": f"c{i}", "seed": s, "run_id": f"{i}-{s}",
             "status": "ok", "iae_pos_post": 0.1} for i in range(n) for s in range(2)]
    pd.DataFrame(rows).to_parquet(tmp_path / "metrics.parquet", index=False)
    proc = subprocess.run([sys.executable, "-m", "wmr_exp.report", str(tmp_path), "--no-pdf"], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{n} controllers, more than a report compares ({MAX_CONTROLLERS}" in lines[0], lines
    assert not (tmp_path / "report.html").exists()
