"""Forged archives that an earlier verifier called "OK" (issue 19, point 1), and a second set made
the same way: each is edited, resealed as the packer would (archive.json's sizes, the RO-Crate,
MANIFEST.sha256, repacked with zipio.write_zip) and must now fail, naming what is forged."""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import archive_forge as F
from sweep_util import tiny_sweep
from wmr_exp.archive import pack, verify

REPO = Path(__file__).resolve().parent.parent
RUNS = ("controller=no_adapt,output.mcap=False,sim.duration=1", "controller=paper,output.mcap=False,sim.duration=1")


@pytest.fixture(scope="module")
def archive(tmp_path_factory) -> Path:
    d = tiny_sweep(tmp_path_factory, "forged")
    out = tmp_path_factory.mktemp("forged_zip") / "tiny.zip"
    pack([d], out, log=lambda m: None)
    return out


@pytest.fixture(scope="module")
def reported(tmp_path_factory) -> Path:
    """A sweep with its report: HTML, figures and PDF."""
    d = tiny_sweep(tmp_path_factory, "reported")
    proc = subprocess.run([sys.executable, "-m", "wmr_exp.report", str(d)], cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = tmp_path_factory.mktemp("reported_zip") / "tiny.zip"
    pack([d], out, log=lambda m: None)
    return out


def _verify(target, **kwargs) -> tuple[int, str]:
    buf = io.StringIO()
    code = verify(target, out=buf, err=io.StringIO(), jobs=1, **kwargs)
    return code, buf.getvalue()


def _forged(archive: Path, tmp_path: Path, edit) -> Path:
    root = F.unpack(archive, tmp_path / "root")
    edit(root)
    return F.reseal(root, tmp_path / "forged.zip")


# ---------------------------------------------------------------- issue 19, point 1

@pytest.mark.xdist_group("forged-archive")
def test_swapped_controller_labels_fail(archive, tmp_path):
    """metrics.parquet credits paper's run to no_adapt and back: a report from it would too."""
    def swap(root):
        df = F.summary(root)
        df["controller"] = list(reversed(df["controller"]))
        F.set_summary(root, df)

    code, out = _verify(_forged(archive, tmp_path, swap))
    assert code == 1, out
    assert "checksums: all" in out and "verify: OK" not in out
    assert ("FAIL sweeps/tiny/metrics.parquet: column controller: 2 of 2 rows differ from the runs' "
            ".hydra/overrides.yaml") in out


@pytest.mark.xdist_group("forged-archive")
def test_labels_swapped_in_the_run_folders_too_fail(archive, tmp_path):
    """The forger swaps the runs' overrides (and Hydra's record of them) as well: the overrides no
    longer compose to the config each run was run from."""
    def swap(root):
        df = F.summary(root)
        df["controller"] = list(reversed(df["controller"]))
        F.set_summary(root, df)
        for run, other in zip(RUNS, reversed(RUNS)):
            for rel in (".hydra/overrides.yaml", ".hydra/hydra.yaml"):
                src = (root / "sweeps/tiny" / other / rel).read_text()
                (root / "sweeps/tiny" / run / f"{rel}.new").write_text(src)
        for run in RUNS:
            for rel in (".hydra/overrides.yaml", ".hydra/hydra.yaml"):
                (root / "sweeps/tiny" / run / f"{rel}.new").replace(root / "sweeps/tiny" / run / rel)
        doc = F.index(root)
        for r in doc["runs"]:
            r["overrides"] = yaml.safe_load((root / r["path"] / ".hydra/overrides.yaml").read_text())
        F.set_index(root, doc)
        for run in RUNS:
            prov = json.loads((root / "sweeps/tiny" / run / "provenance.json").read_text())
            overrides = yaml.safe_load((root / "sweeps/tiny" / run / ".hydra/overrides.yaml").read_text())
            prov["overrides"] = " ".join(overrides)
            (root / "sweeps/tiny" / run / "provenance.json").write_text(json.dumps(prov))

    code, out = _verify(_forged(archive, tmp_path, swap), sample=0)
    assert code == 1, out
    for run, other in zip(RUNS, ("paper", "no_adapt")):
        name = run.split(",")[0].split("=")[1]
        assert (f"FAIL sweeps/tiny/{run}/.hydra/overrides.yaml: its overrides do not compose to config.yaml: "
                f"controller.name is '{name}', the overrides give '{other}'") in out, out
    assert "column controller" not in out  # the table agrees with the (forged) overrides now


@pytest.mark.xdist_group("forged-archive")
def test_duplicated_rows_fail(archive, tmp_path):
    import pandas as pd

    def dup(root):
        df = F.summary(root)
        F.set_summary(root, pd.concat([df, df.iloc[[1]]], ignore_index=True))

    code, out = _verify(_forged(archive, tmp_path, dup), sample=0)
    assert code == 1, out
    assert "1 runs have more than one row" in out and "3 rows for 2 archived runs" in out

    def replace(root):
        df = F.summary(root)
        F.set_summary(root, pd.concat([df.iloc[[1]], df.iloc[[1]]], ignore_index=True))

    code, out = _verify(_forged(archive, tmp_path / "b", replace), sample=0)
    assert code == 1 and "no row for the archived run controller=no_adapt" in out, out


@pytest.mark.slow
def test_edited_report_fails_and_an_honest_one_is_checked(reported, tmp_path):
    """An honest report is re-rendered and matches (HTML byte for byte, the PDF's text and images);
    an edited HTML, and a PDF with a page left out, fail."""
    from pypdf import PdfReader, PdfWriter

    code, out = _verify(reported)
    assert code == 0, out
    assert "report tiny: re-rendered from the archive" in out
    assert "NOT VERIFIED" not in out

    def edit(root):
        path = root / "sweeps/tiny/report.html"
        text = path.read_text()
        path.write_text(text.replace("no_adapt", "no_adapt (best)", 1))
        pdf = root / "sweeps/tiny/report.pdf"
        writer = PdfWriter()
        for page in PdfReader(pdf).pages[:-1]:
            writer.add_page(page)
        with open(pdf, "wb") as fh:
            writer.write(fh)

    code, out = _verify(_forged(reported, tmp_path, edit))
    assert code == 1, out
    assert "FAIL sweeps/tiny/report.html: not what the re-rendered report is" in out
    assert "FAIL sweeps/tiny/report.pdf: its text or images are not those of the re-rendered report" in out


@pytest.mark.xdist_group("forged-archive")
def test_edited_conf_in_the_snapshot_fails(archive, tmp_path):
    def edit(root):
        path = root / "code/src/conf/controller/paper.yaml"
        path.write_text(path.read_text() + "# tuned by hand\n")

    code, out = _verify(_forged(archive, tmp_path, edit), sample=0)
    assert code == 1, out
    assert "FAIL code/src/conf/controller/paper.yaml: differs from commit" in out
    snapshot = next(line for line in out.splitlines() if line.strip().startswith("snapshot:"))
    assert snapshot.endswith(", 1 differ"), snapshot  # not "the same as this checkout"


# ---------------------------------------------------------------- a second set, made the same way

def _edit_text(rel: str, old: str, new: str):
    def edit(root):
        path = root / rel
        text = path.read_text()
        assert old in text, (rel, old)
        path.write_text(text.replace(old, new, 1))
    return edit


def _edit_summary(fn):
    def edit(root):
        F.set_summary(root, fn(F.summary(root)))
    return edit


def _edit_json(rel: str, fn):
    def edit(root):
        doc = json.loads((root / rel).read_text())
        fn(doc)
        (root / rel).write_text(json.dumps(doc, indent=2, sort_keys=True))
    return edit


def _column(name, value):
    def fn(df):
        df.loc[0, name] = value
        return df
    return fn


SECOND = {
    "error_cell": (_edit_summary(_column("error", "numerical blow-up")), "column error: 1 of 2 rows differ"),
    "status_cell": (_edit_summary(_column("status", "diverged")), "column status: 1 of 2 rows differ"),
    "metric_cell": (_edit_summary(_column("iae_pos", 0.001)), "column iae_pos: 1 of 2 rows differ"),
    "dropped_column": (_edit_summary(lambda df: df.drop(columns=["chatter_rms"])), "missing chatter_rms"),
    "junk_column": (_edit_summary(lambda df: df.assign(reviewer_note="all good")), "extra reviewer_note"),
    "reordered": (_edit_summary(lambda df: df[[*df.columns[::-1]]]), "in another order"),
    "seed_as_text": (_edit_summary(lambda df: df.assign(seed=df["seed"].astype(str))), "column seed holds texts"),
    "readme": (_edit_text("README.md", "simulation runs", "hardware runs"), "FAIL README.md: differs"),
    "commands": (_edit_text("commands.txt", "# sweep tiny", "# sweep tiny (GPU)"), "FAIL commands.txt: differs"),
    "citation": (_edit_text("CITATION.cff", "Ye", "Yeh"), "FAIL CITATION.cff: differs"),
    "index_status": (_edit_json("archive.json", lambda d: d["runs"][0].update(status="failed")),
                     "runs sweeps/tiny/controller=no_adapt"),
    "index_counts": (_edit_json("archive.json", lambda d: d["sweeps"][0].update(statuses={"ok": 3})),
                     "n_runs/statuses"),
    "provenance_seed": (_edit_json(f"sweeps/tiny/{RUNS[0]}/provenance.json", lambda d: d.update(seed="7")),
                        "provenance.json: seed is '7'"),
    "hydra_config": (_edit_text(f"sweeps/tiny/{RUNS[0]}/.hydra/config.yaml", "seed: 0", "seed: 5"),
                     ".hydra/config.yaml: does not resolve to config.yaml: seed is 5"),
    "version_runs": (_edit_json("code/version.json", lambda d: d["runs"]["git_commits"].update(x=1)),
                     "FAIL code/version.json: runs is"),
    "template": (_edit_text("code/src/report_templates/report.html.j2", "<h2>", "<h2 class='x'>"),
                 "FAIL code/src/report_templates/report.html.j2: differs from commit"),
    "added_conf": (lambda root: (root / "code/src/conf/evil.yaml").write_text("a: 1\n"),
                   "FAIL code/src/conf/evil.yaml: not in commit"),
    "removed_conf": (lambda root: (root / "code/src/conf/trajectory/circle.yaml").unlink(),
                     "FAIL code/src/conf/trajectory/circle.yaml: in commit"),
    "checksums": (_edit_json(f"sweeps/tiny/{RUNS[0]}/checksums.json",
                             lambda d: d["timeseries.parquet"].update(sha256="0" * 64)),
                  "checksums.json: timeseries.parquet: {'bytes'"),
    "unused_input": (lambda root: (root / "inputs/0000000000000000").mkdir(parents=True)
                     or (root / "inputs/0000000000000000/x.csv").write_text("t,x,y\n"),
                     "FAIL inputs/0000000000000000/x.csv: not named"),
}


# forgeries of different files (or columns) go into one archive, each named by its own line;
# those that change metrics.parquet's columns, which would name each other, go alone
BATCHES = {
    "cells": ["error_cell", "status_cell", "metric_cell"],
    **{case: [case] for case in ("dropped_column", "junk_column", "reordered", "seed_as_text")},
    "files": sorted(set(SECOND) - {"error_cell", "status_cell", "metric_cell", "dropped_column", "junk_column",
                                   "reordered", "seed_as_text"}),
}


@pytest.mark.xdist_group("forged-archive")
@pytest.mark.parametrize("batch", sorted(BATCHES))
def test_second_set_of_forgeries_fails(archive, tmp_path, batch):
    def edit(root):
        for case in BATCHES[batch]:
            SECOND[case][0](root)

    code, out = _verify(_forged(archive, tmp_path, edit), sample=0)
    assert code == 1, out
    for case in BATCHES[batch]:
        assert SECOND[case][1] in out, (case, out)
    assert "verify: FAILED" in out and "Traceback" not in out


def test_overrides_that_cannot_be_composed_here_are_checked_key_by_key():
    """A preset from a package the verifier lacks (test_own_controller): each override must be what
    the config holds (controller=NAME: its controller.name); another group cannot be checked so."""
    from wmr_exp.archive.runfiles import key_differences
    from wmr_exp.experiment.compose import compose_plain

    cfg = compose_plain(["controller=paper", "sim.duration=2", "seed=3"])
    assert key_differences(["controller=paper", "sim.duration=2", "seed=3"], cfg) == []
    assert key_differences(["controller=classic_smc", "sim.duration=2", "seed=4"], cfg) == [
        "controller: the config holds 'paper', the override 'classic_smc'",
        "seed: the config holds 3, the override 4"]
    assert key_differences(["disturbance=step"], cfg) is None
