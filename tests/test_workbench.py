"""The workbench across sweeps (issue 23, point 3): ``wmr_exp.load_sweep``, ``wmr-exp runs``,
``wmr-exp compare`` and the documented DuckDB query, on real small sweeps.

Sweep A is the session's "s3" sweep of tests/test_report.py (made once: report_util.shared);
sweep B runs two of its controllers on the same scenarios and seeds with a heavier robot.
"""

from __future__ import annotations

import json
import re
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

import wmr_exp
from report_util import ROOT, build_sweep3, make_sweep, shared
from wmr_exp.report.load import SeriesError
from wmr_exp.report.load import load_sweep as report_load

B_OVERRIDES = ("controller=paper,no_adapt", "disturbance=none,random", "seed=0,1,2", "sim.duration=3",
               "metrics.t_transient=1", "plant.m=4.4")


@pytest.fixture(scope="module")
def sweep_a(tmp_path_factory) -> Path:
    return shared(tmp_path_factory, "s3", build_sweep3)


@pytest.fixture(scope="module")
def sweep_b(tmp_path_factory) -> Path:
    return shared(tmp_path_factory, "wb-heavier", lambda d: make_sweep(d, *B_OVERRIDES))


def linked_copy(src: Path, dst: Path) -> Path:
    """A copy of a sweep folder made of hard links (no data copied; the original is not touched)."""
    shutil.copytree(src, dst, copy_function=os.link)
    return dst


def workbench(*args, cwd) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wmr_exp", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=120, env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.mark.xdist_group("s3")
def test_load_sweep_is_the_reports_reader_with_each_runs_folder(sweep_a):
    s = wmr_exp.load_sweep(sweep_a)
    ref = report_load(sweep_a)
    pd.testing.assert_frame_equal(s.metrics, ref.df)
    assert (s.controllers, s.scenarios, s.seeds) == (ref.controllers, ref.scenarios, ref.seeds)
    raw = pd.read_parquet(sweep_a / "metrics.parquet")
    assert len(s) == len(raw) == 18 and s.status_counts == {"ok": 18}
    runs = s.runs(controller="classic_smc", disturbance="random", seed=[1, 2])
    assert [r.seed for r in runs] == [1, 2] and all(r.scenario == "random" for r in runs)
    run = runs[0]
    assert run.config()["controller"]["name"] == "classic_smc" and run.config()["disturbance"]["random"]["kind"] == "random"
    assert run.provenance()["run_id"] == run.run_id == s.run(run.run_id).run_id
    row = raw.set_index("run_dir").loc[run.run_dir]
    assert run.metrics["iae_pos_post"] == row["iae_pos_post"]
    ts = run.timeseries(["t", "x_e", "no_such_column"])
    want = pd.read_parquet(sweep_a / run.run_dir / "timeseries.parquet", columns=["t", "x_e"])
    pd.testing.assert_frame_equal(ts, want)
    assert s.commit() == run.provenance()["git_commit"]


@pytest.mark.xdist_group("s3")
def test_a_run_folder_outside_the_sweep_is_not_read(sweep_a, tmp_path):
    d = tmp_path / "hostile"
    d.mkdir()
    df = pd.read_parquet(sweep_a / "metrics.parquet")
    first = df["run_dir"].iloc[0]
    (tmp_path / "outside").symlink_to(sweep_a / first)
    df.loc[0, "run_dir"] = "../outside"
    df.loc[1, "run_dir"] = "link"
    (d / "link").symlink_to(sweep_a / df["run_dir"].iloc[2])
    df.to_parquet(d / "metrics.parquet")
    s = wmr_exp.load_sweep(d)
    for rd in ("../outside", "link"):
        run = s.run(rd)
        assert run.config() == {} and run.provenance() == {}
        with pytest.raises(SeriesError):
            run.timeseries()


def _study(d: Path, sweep: Path) -> Path:
    """A tuning study's folder as the tuner leaves it: trial_<n>/trial.json and the training runs."""
    df = pd.read_parquet(sweep / "metrics.parquet")
    for n, status in enumerate(("ok", "diverged")):
        t = d / f"trial_{n}"
        t.mkdir(parents=True)
        runs = []
        for rd in df["run_dir"].iloc[[0, 3]]:
            name = rd.replace(",seed=", ",x=") + f",seed={1000 + n}"
            linked_copy(sweep / rd, t / name)
            runs.append({"run": name, "status": status, "run_id": "r"})
        (t / "trial.json").write_text(json.dumps({"trial": n, "controller": "classic_smc", "params": {},
                                                  "objective": 1.0, "runs": runs}))
    (d / "study.log").write_text("")
    return d


@pytest.mark.xdist_group("s3")
def test_runs_lists_every_sweep_and_study_with_filters(sweep_a, sweep_b, tmp_path, capsys, monkeypatch):
    from wmr_exp.workbench.cli import main

    out = tmp_path / "outputs"
    linked_copy(sweep_a, out / "sweeps" / "s3")
    linked_copy(sweep_b, out / "multirun" / "heavier")
    _study(out / "tune" / "classic_smc", sweep_a)
    (out / "sweeps" / "broken").mkdir()
    (out / "sweeps" / "broken" / "metrics.parquet").write_bytes(b"PAR1 not parquet")
    (out / "sweeps" / "elsewhere").symlink_to(sweep_a)  # not followed
    proc = workbench("runs", "--json", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    got = {e["path"]: e for e in map(json.loads, proc.stdout.splitlines())}
    assert sorted(got) == ["multirun/heavier", "sweeps/broken", "sweeps/s3", "tune/classic_smc"]
    a, b, study = got["sweeps/s3"], got["multirun/heavier"], got["tune/classic_smc"]
    assert (a["kind"], a["runs"], a["status"], a["controllers"], a["scenarios"]) == \
        ("sweep", 18, {"ok": 18}, ["paper", "no_adapt", "classic_smc"], ["none", "random"])
    commit = json.loads((sweep_a / pd.read_parquet(sweep_a / "metrics.parquet")["run_dir"][0] /
                         "provenance.json").read_text())["git_commit"]
    assert a["commit"] == b["commit"] == study["commit"] == commit
    assert (study["kind"], study["status"], study["controllers"]) == ("study", {"diverged": 2, "ok": 2},
                                                                       ["classic_smc"])
    assert len(study["scenarios"]) == 2 and "corrupt" in got["sweeps/broken"]["problem"]
    monkeypatch.chdir(tmp_path)
    assert main(["runs", "outputs", "--controller", "classic*", "--kind", "sweep"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and "sweeps/s3" in lines[1] and "ok=18" in lines[1]
    assert main(["runs", "--since", "not-a-date"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--since" in err


@pytest.mark.xdist_group("s3")
def test_compare_names_the_change_and_tests_the_matching_runs(sweep_a, sweep_b, tmp_path):
    from wmr_exp.workbench.compare import compare

    cmp = compare(sweep_a, sweep_b)
    assert cmp.only["controllers"] == (["classic_smc"], []) and cmp.only["seeds"] == ([], [])
    assert ("plant.m", ["4.0"], ["4.4"]) in cmp.config
    assert all(k.split(".")[0] not in ("controller", "disturbance", "seed") for k, _, _ in cmp.config)
    assert set(cmp.code["code_hash"][0]) == set(cmp.code["code_hash"][1])
    frame = cmp.frame()
    a, b = (pd.read_parquet(p / "metrics.parquet") for p in (sweep_a, sweep_b))
    n_tests = 0
    for ctrl in ("paper", "no_adapt"):
        xa = a[(a.controller == ctrl) & (a.disturbance == "random")].sort_values("seed")
        xb = b[(b.controller == ctrl) & (b.disturbance == "random")].sort_values("seed")
        for m in ("iae_pos_post", "control_effort"):
            row = frame[(frame.controller == ctrl) & (frame.scenario == "random") & (frame.metric == m)].iloc[0]
            assert row.mean_a == pytest.approx(xa[m].mean()) and row.mean_b == pytest.approx(xb[m].mean())
            d = xb[m].to_numpy() - xa[m].to_numpy()
            assert row.median_diff == pytest.approx(np.median(d)) and row.pairs == 3
            assert row.p == pytest.approx(stats.wilcoxon(d, method="exact").pvalue)
            n_tests += 1
        # the disturbance-free scenario's runs do not depend on the seed: one run each, no test
        none = frame[(frame.controller == ctrl) & (frame.scenario == "none")]
        assert none.p.isna().all() and none.note.str.contains("seeds do not change").all()
    assert cmp.family.size >= n_tests and not math.isnan(frame.p_holm.dropna().min())
    assert (frame.p_holm.dropna() >= frame.p.dropna()).all()
    proc = workbench("compare", sweep_a, sweep_b, "--csv", tmp_path / "cmp.csv", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "plant.m: 4.0 -> 4.4" in proc.stdout and "only in A: classic_smc" in proc.stdout
    csv = pd.read_csv(tmp_path / "cmp.csv", keep_default_na=False, na_values=["NaN", "nan", ""])
    pd.testing.assert_frame_equal(csv.drop(columns="note"), frame.drop(columns="note"), check_dtype=False)
    assert csv.note.fillna("").tolist() == frame.note.tolist()


@pytest.mark.xdist_group("s3")
def test_the_documented_duckdb_query_reads_every_sweep(sweep_a, sweep_b, tmp_path, monkeypatch):
    import duckdb

    from wmr_exp.workbench import DUCKDB_QUERY

    linked_copy(sweep_a, tmp_path / "outputs" / "sweeps" / "a")
    linked_copy(sweep_b, tmp_path / "outputs" / "sweeps" / "b")  # one more column (plant.m): union_by_name
    monkeypatch.chdir(tmp_path)
    got = duckdb.sql(DUCKDB_QUERY).df()
    want = pd.concat([pd.read_parquet(p / "metrics.parquet").assign(sweep=n) for n, p in (("a", sweep_a), ("b", sweep_b))])
    want = want[want.status == "ok"].groupby(["sweep", "controller"])["iae_pos_post"].agg(["count", "median"])
    assert len(got) == len(want) == 5
    for r in got.itertuples():
        assert r.runs == want.loc[(r.sweep, r.controller), "count"]
        assert r.median_iae_pos_post == pytest.approx(want.loc[(r.sweep, r.controller), "median"])


@pytest.mark.xdist_group("s3")
def test_export_mlflow_writes_one_run_per_run_folder_under_a_parent(sweep_a, tmp_path, monkeypatch, capsys):
    pytest.importorskip("mlflow")
    from mlflow import MlflowClient

    from wmr_exp.workbench.compare import flatten
    from wmr_exp.workbench.mlflow_export import export_mlflow

    monkeypatch.setenv("MLFLOW_ALLOW_FILE_STORE", "true")  # MLflow 3 asks for it before it opens a file store
    uri = (tmp_path / "mlruns").as_uri()
    out = export_mlflow(sweep_a, tracking_uri=uri)
    client = MlflowClient(tracking_uri=uri)
    runs = client.search_runs([out["experiment_id"]], max_results=1000)
    assert len(runs) == 19 and out["runs"] == 18
    children = {r.data.tags["run_id"]: r for r in runs if r.data.tags.get("mlflow.parentRunId") == out["parent_run_id"]}
    raw = pd.read_parquet(sweep_a / "metrics.parquet")
    assert len(children) == 18 and set(children) == set(raw["run_id"])
    for row in raw.itertuples():
        r = children[row.run_id]
        folder = sweep_a / row.run_dir
        assert r.data.tags["status"] == row.status and r.data.tags["controller"] == row.controller
        assert r.data.tags["scenario"] == row.disturbance and r.data.tags["wmr.run_folder"] == folder.resolve().as_uri()
        assert r.data.metrics["iae_pos_post"] == row.iae_pos_post
        assert ("onset_peak" in r.data.metrics) == (not math.isnan(row.onset_peak))
        cfg = flatten(wmr_exp.load_sweep(sweep_a).config(row.run_dir))
        assert r.data.params == {k: v for k, v in cfg.items()} and r.data.params["plant.m"] == "4.0"
        assert r.info.status == "FINISHED"
    one = next(iter(children.values()))
    assert {a.path for a in client.list_artifacts(one.info.run_id)} == {"config.yaml", "metrics.json", "provenance.json"}
    # exported again: the same parent, no run twice; a child an interrupted export left running is redone
    client.delete_run(one.info.run_id)
    half = client.create_run(out["experiment_id"], tags={"mlflow.parentRunId": out["parent_run_id"],
                                                           "run_id": one.data.tags["run_id"]})
    again = export_mlflow(sweep_a, tracking_uri=uri)
    assert again["parent_run_id"] == out["parent_run_id"] and again["reused"] == 17 and again["runs"] == 18
    runs = client.search_runs([out["experiment_id"]], max_results=1000)
    assert len(runs) == 19 and half.info.run_id not in {r.info.run_id for r in runs}
    assert sorted(again["run_ids"]) == sorted(r.info.run_id for r in runs if r.info.run_id != out["parent_run_id"])
    # the command line does the same (in this process: python -m wmr_exp dispatches to this main)
    from wmr_exp.workbench.cli import main

    assert main(["export", "mlflow", str(sweep_a), "--tracking-uri", uri, "--experiment", "again"]) == 0
    assert "18 runs" in capsys.readouterr().out and client.get_experiment_by_name("again") is not None


@pytest.mark.xdist_group("s3")
def test_the_notebook_runs_on_a_sweep(sweep_b, tmp_path, monkeypatch):
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")

    nb = jupytext.read(ROOT / "examples" / "notebooks" / "compare_sweep.py")
    monkeypatch.setenv("WMR_SWEEP", str(sweep_b))
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
                            ).execute()
    outputs = [o for cell in nb.cells if cell.cell_type == "code" for o in cell.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 2  # the custom comparison and the run's series
    text = "".join(o.get("text", "") for o in outputs)
    assert "controller=paper" in text and " ok paper" in text


# --------------------------------------------------------------------------- point 5: tables and figures for a paper
def _tex_rows(text: str) -> tuple[int, list[list[str]]]:
    """A booktabs tabular's column count and its rows' cells; AssertionError when it is not one."""
    lines = [ln for ln in text.splitlines() if ln and not ln.startswith("%")]
    assert lines[0].startswith(r"\begin{tabular}{") and lines[-1] == r"\end{tabular}"
    cols = len(lines[0][len(r"\begin{tabular}{"):-1])
    assert [ln for ln in lines if ln in (r"\toprule", r"\midrule", r"\bottomrule")] == \
        [r"\toprule", r"\midrule", r"\bottomrule"]
    rows = []
    for ln in lines[1:-1]:
        if ln.startswith("\\") and ln.endswith("rule"):
            continue
        assert ln.endswith(r" \\")
        body = ln[:-3]
        assert body.count("{") == body.count("}")
        assert not re.search(r"(?<!\\)[_%&#]", body.replace(" & ", " ")), ln  # every special character escaped
        rows.append(body.split(" & "))
        assert len(rows[-1]) == cols
    return cols, rows


@pytest.mark.xdist_group("s3")
def test_tables_and_figures_for_a_paper(sweep_a):
    html = (sweep_a / "report.html").read_text()
    tables = sweep_a / "tables"
    names = sorted(p.name for p in tables.iterdir())
    assert names and all(f'href="tables/{n}"' in html for n in names)
    metrics = re.findall(r'<table class="headline metrics" id="headline-(\w+)"', html)
    assert metrics and all(f"headline_{m}.csv" in names and f"headline_{m}.tex" in names for m in metrics)
    for m in metrics:  # the CSV's numbers are the HTML cells' (data-mean/lo/hi at full precision)
        block = html.split(f'id="headline-{m}"')[1].split("</table>")[0]
        csv = pd.read_csv(tables / f"headline_{m}.csv")
        assert len(csv) == 6
        mean, lo, hi = (next(c for c in csv.columns if c.startswith(p)) for p in ("mean (", "ci_lo (", "ci_hi ("))
        for _, r in csv.iterrows():
            row = html_row(block, r["scenario"], r["controller"])
            np.testing.assert_array_equal(np.array([r[mean], r[lo], r[hi]], float), np.array(row[:3], float))
            assert r["n"] == row[3]
        cols, rows = _tex_rows((tables / f"headline_{m}.tex").read_text())
        assert cols == 4 and rows[0][1:] == ["paper", r"no\_adapt", r"classic\_smc"] and "(" in rows[0][0]
        assert [r[0] for r in rows[1:]] == ["none", "random"]
    # all pairs: the pooled signed-rank test of log(a / b) over the scenario x seed blocks (a deterministic scenario
    # is one block), recomputed here with scipy
    pairs = pd.read_csv(tables / "pairs_iae_pos_post.csv")
    raw = pd.read_parquet(sweep_a / "metrics.parquet")
    row = pairs[(pairs.a == "paper") & (pairs.b == "classic_smc")].iloc[0]
    blocks = lambda c: np.r_[raw[(raw.controller == c) & (raw.disturbance == "none")].iae_pos_post.iloc[:1],  # noqa: E731
                             raw[(raw.controller == c) & (raw.disturbance == "random")].sort_values("seed").iae_pos_post]
    d = np.log(blocks("paper")) - np.log(blocks("classic_smc"))
    assert row.blocks == len(d) == 4 and row.median_ratio_a_over_b == pytest.approx(math.exp(np.median(d)))
    assert row.p == pytest.approx(stats.wilcoxon(d, method="exact").pvalue)
    cols, rows = _tex_rows((tables / "pairs_iae_pos_post.tex").read_text())
    assert cols == 4 and "(m\\,s)" in rows[0][0] and [r[1 + r_i] for r_i, r in enumerate(rows[1:])] == ["--"] * 3
    # the ranking: each block's ranks (1 = lowest) averaged, and Friedman's test, recomputed with scipy
    rank = pd.read_csv(tables / "ranking.csv")
    ctrls = ["paper", "no_adapt", "classic_smc"]
    x = np.column_stack([blocks(c) for c in ctrls])
    mine = rank[rank.metric == "iae_pos_post"].set_index("controller")
    np.testing.assert_allclose(mine.loc[ctrls, "avg_rank"], stats.rankdata(x, axis=1).mean(axis=0), rtol=1e-12)
    assert (mine.blocks == 4).all()
    assert mine.friedman_p.iloc[0] == pytest.approx(stats.friedmanchisquare(*x.T).pvalue, rel=1e-9)
    cols, rows = _tex_rows((tables / "ranking.tex").read_text())
    assert cols == 1 + 3 + 3 and rows[0][1:4] == ["paper", r"no\_adapt", r"classic\_smc"]
    # the reference table: each controller against paper per scenario (over the seeds), as on page 1
    ref = pd.read_csv(tables / "reference_iae_pos_post.csv")
    r = ref[(ref.scenario == "random") & (ref.controller == "classic_smc")].iloc[0]
    one = lambda c: raw[(raw.controller == c) & (raw.disturbance == "random")].sort_values("seed").iae_pos_post.to_numpy()  # noqa: E731
    d = one("classic_smc") - one("paper")
    assert r.reference == "paper" and r.n == 3 and r["median_diff (m·s)"] == pytest.approx(np.median(d), rel=1e-12)
    assert r.p == pytest.approx(stats.wilcoxon(d, method="exact").pvalue)
    assert r["ci_lo (m·s)"] <= r["median_diff (m·s)"] <= r["ci_hi (m·s)"]
    cols, rows = _tex_rows((tables / "reference_iae_pos_post.tex").read_text())
    assert cols == 3 and [r[0] for r in rows[1:]] == ["random"] and "paper" in rows[0][0]
    # every figure also as a vector PDF beside it
    figs = sweep_a / "report_figures"
    shown = [p for p in figs.iterdir() if p.suffix in (".svg", ".png") and not p.name.endswith(".print.png")]
    assert shown
    for p in shown:
        pdf = (figs / f"{p.stem}.pdf").read_bytes()
        assert pdf.startswith(b"%PDF-") and pdf.rstrip().endswith(b"%%EOF")


def html_row(block: str, scenario: str, controller: str) -> tuple[float, float, float, int]:
    """The data-* numbers of one headline cell in the HTML."""
    part = block.split(f'<tr data-scenario="{scenario}">')[1].split("</tr>")[0]
    m = re.search(rf'data-controller="{re.escape(controller)}" data-mean="([^"]*)" data-lo="([^"]*)" '
                  rf'data-hi="([^"]*)" data-n="(\d+)"', part)
    return float(m[1]), float(m[2]), float(m[3]), int(m[4])
