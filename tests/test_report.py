"""The sweep report (wmr_exp.report) on real sweeps made through the CLI.

Every expected number is computed here from ``metrics.parquet`` with numpy/scipy, not taken
from the report's code. The HTML's tables carry each cell's numbers in ``data-*`` attributes
(full precision) next to the rounded text; both are checked. Headless Chromium and poppler's
``pdftoppm`` are used when installed (``make sysdeps``) and the tests that need them skip
with the reason otherwise.
"""

from __future__ import annotations

import fcntl
import html as htmllib
import math
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from wmr_exp.report import ReportInputError, render_report

ROOT = Path(__file__).resolve().parents[1]
TABLE_METRICS = ("iae_pos_post", "peak_err_post", "onset_peak", "recovery_time", "chatter_rms", "control_effort",
                 "switch_rate", "xi_drift")
TEST_METRICS = TABLE_METRICS[:6]  # the headline set (SPEC §6.1) is tested
SECTION_TITLES = ("1. paper against every other controller", "2. paper against each controller, per scenario",
                  "3. Every pair of controllers", "4. Ranking across scenarios", "5. Failure as time to event",
                  "6. The paper's claims", "7. Findings", "8. Where the setup departs from the paper", "Method",
                  "Appendices", "S. Setup: scenarios and controllers", "B. The runs",
                  "C. Provenance")
PAPER_CAPTIONS = ("Fig. 3. Circular track tracking.", "Fig. 4. Circular trajectory tracking error.",
                  "Fig. 5. Linear and angular velocity.", "Fig. 6. Adaptive control torque.",
                  "Fig. 7. Disturbance.", "Fig. 8. Adaptive gains.")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
PDFTOPPM = shutil.which("pdftoppm")


# --------------------------------------------------------------------------- helpers
def cli(*args, timeout=300):
    proc = subprocess.run([sys.executable, "-m", "wmr_exp", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return proc


def report_cli(*args):
    return subprocess.run([sys.executable, "-m", "wmr_exp.report", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def make_sweep(path: Path, *overrides) -> Path:
    """A multirun through the real CLI, without its report (the tests render it)."""
    cli("-m", *overrides, f"hydra.sweep.dir={path}", "hydra/launcher=basic", "sweep.report=false")
    assert (path / "metrics.parquet").is_file(), "the sweep did not write metrics.parquet"
    return path


class Cells(HTMLParser):
    """Every element with a data-metric attribute: its attributes, its table's id and its text."""

    def __init__(self):
        super().__init__()
        self.cells, self.tables, self._open = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append(a.get("id", ""))
        if tag == "td" and "data-metric" in a:
            self._open.append({**a, "table": self.tables[-1] if self.tables else "", "text": ""})

    def handle_endtag(self, tag):
        if tag == "td" and self._open:
            self.cells.append(self._open.pop())

    def handle_data(self, data):
        if self._open:
            self._open[-1]["text"] += data


def parse_cells(html: str) -> list[dict]:
    p = Cells()
    p.feed(html)
    return p.cells


def num(s: str) -> float:
    special = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan, "": math.nan}
    return special[s] if s in special else float(s)


def scenario_ids(html: str) -> dict[str, str]:
    """scenario name -> slug of its section."""
    return {htmllib.unescape(m.group(2)): m.group(1)
            for m in re.finditer(r'<table class="sortable metrics cmp" id="cmp-([^"]+)" data-scenario="([^"]*)"', html)}


def pdf_text(path: Path) -> str:
    pypdf = pytest.importorskip("pypdf", reason="pypdf (pip install -e '.[dev]') reads the PDF's text back")
    return "\n".join(page.extract_text() or "" for page in pypdf.PdfReader(str(path)).pages)


def expected_ci(values) -> tuple[float, float, float, int]:
    """Mean and its 95 % BCa bootstrap CI, computed here by scipy.stats.bootstrap from the report's bootstrap
    distribution (its seeded resamples: wmr_exp.report.bootstrap.mean_distribution)."""
    from types import SimpleNamespace

    from wmr_exp.report.bootstrap import mean_distribution

    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    n = len(x)
    mean = float(np.mean(x))
    if n < 3 or np.all(x == x[0]):
        return mean, math.nan, math.nan, n
    dist = SimpleNamespace(bootstrap_distribution=mean_distribution(x[:, None])[:, 0])
    ci = stats.bootstrap((x,), np.mean, method="BCa", n_resamples=0, confidence_level=0.95,
                         bootstrap_result=dist).confidence_interval
    return mean, float(ci.low), float(ci.high), n


def holm_by_hand(p: list[float]) -> list[float]:
    """Holm's step-down adjustment written out: sorted p_(i) times (m - i + 1), running maximum, capped at 1."""
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    out, running = [0.0] * m, 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def chromium(args: list[str], tmp: Path, timeout=120) -> subprocess.CompletedProcess:
    base = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-dev-shm-usage", "--hide-scrollbars", f"--user-data-dir={tmp / 'chromium-profile'}",
            "--enable-logging=stderr", "--v=0"]
    return subprocess.run(base + args, capture_output=True, text=True, timeout=timeout)


def console_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


def not_blank(png: Path) -> float:
    from PIL import Image

    im = np.asarray(Image.open(png).convert("L"), dtype=float)
    return float(im.std())


# --------------------------------------------------------------------------- sweeps (made once per test session)
def shared(tmp_path_factory, name: str, build) -> Path:
    """``build(path)`` once for the whole session, also across pytest-xdist workers (a file lock)."""
    base = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        base = base.parent  # shared by the workers of one run
    path = base / f"report-{name}"
    with open(base / f"report-{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            if not (base / f"report-{name}.done").exists():
                if path.exists():
                    shutil.rmtree(path)
                build(path)
                (base / f"report-{name}.done").write_text("")
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)
    return path


from report_util import build_paper  # noqa: E402 - shared as "paper" with tests/test_report_look.py
from report_util import build_sweep3 as _sweep3  # noqa: E402 - shared as "s3" with tests/test_workbench.py


SMALL = ["controller=paper,no_adapt", "disturbance=random", "seed=0,1", "sim.duration=2", "metrics.t_transient=0.5",
         "sim.divergence_limit=3.05,10000"]


def _small(d):
    """Two seeds; limit 3.05: every run diverges, one of them then fails; limit 10000: all ok, one series corrupt."""
    make_sweep(d, *SMALL)
    runs = {p.name: p for p in d.iterdir() if p.is_dir() and "no_adapt" in p.name}
    fail = next(p for n, p in runs.items() if "seed=1" in n and "limit=3.05" in n)
    corrupt = next(p for n, p in runs.items() if "seed=0" in n and "limit=10000" in n)
    # the run cannot write its series (a folder is in the way): re-running the sweep redoes it, and it fails
    (fail / "metrics.json").unlink()
    (fail / "timeseries.parquet").unlink()
    (fail / "timeseries.parquet").mkdir()
    make_sweep(d, *SMALL)
    (corrupt / "timeseries.parquet").write_bytes(b"this is not parquet\n" * 50)
    (d / "first-render.txt").write_text(repr(render_report(d)["problems"]))


@pytest.fixture(scope="module")
def sweep3(tmp_path_factory) -> Path:
    """3 controllers x 2 disturbances x 3 seeds, 3 s runs; the random disturbance differs per seed."""
    return shared(tmp_path_factory, "s3", _sweep3)


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    """Two seeds, diverged runs, a run that really failed, a corrupt series file (see _small)."""
    return shared(tmp_path_factory, "small", _small)


@pytest.fixture(scope="module")
def paper_sweep(tmp_path_factory) -> Path:
    """The paper sweep, with the report rendered by the sweep itself when it ends (shared with
    tests/test_report_look.py)."""
    return shared(tmp_path_factory, "paper", build_paper)


# --------------------------------------------------------------------------- the paper sweep
@pytest.mark.xdist_group("paper")
def test_paper_sweep_renders_its_report_and_the_papers_figures(paper_sweep):
    assert (paper_sweep / "report.html").is_file() and (paper_sweep / "report.pdf").is_file(), \
        "a sweep renders its report when it ends"
    html = htmllib.unescape((paper_sweep / "report.html").read_text())
    for cap in PAPER_CAPTIONS:
        assert re.search(r"<figcaption><b>Figure \d+\.</b> " + re.escape(cap) + " ", html), cap  # word for word
    assert "Regenerated from run controller=paper,disturbance=sinusoidal" in html
    for f in range(3, 9):
        assert (paper_sweep / "report_figures" / f"paper-fig{f}.svg").is_file()
    svg4 = (paper_sweep / "report_figures" / "paper-fig4.svg").read_text()
    assert "Time (s)" in svg4 and "(rad)" in svg4
    # the departures from the paper's assumptions are stated
    assert "outside the proof's ranges" in html and "ε1 = 4/3" in html and "unwrapped heading" in html
    text = " ".join(pdf_text(paper_sweep / "report.pdf").split())
    for cap in PAPER_CAPTIONS:
        assert cap in text, cap
    assert "git_commit" in text and "git_dirty" in text


# --------------------------------------------------------------------------- tables against metrics.parquet
@pytest.mark.xdist_group("s3")
def test_comparison_table_matches_metrics(sweep3):
    df = pd.read_parquet(sweep3 / "metrics.parquet")
    html = (sweep3 / "report.html").read_text()
    ids = scenario_ids(html)
    assert set(ids) == {"none", "random"}
    cells = [c for c in parse_cells(html) if c["table"].startswith("cmp-")]
    assert len(cells) == 2 * 3 * len(TABLE_METRICS)
    checked_ci = 0
    for c in cells:
        scen = next(s for s, slug in ids.items() if c["table"] == f"cmp-{slug}")
        rows = df[(df["disturbance"] == scen) & (df["controller"] == c["data-controller"])
                  & df["status"].isin(["ok", "lost"])]
        x = rows[c["data-metric"]].to_numpy(dtype=float)
        x = x[~np.isnan(x)]
        if scen == "none":  # deterministic: every seed gives the same run, shown once
            assert not rows["stochastic"].any()
            assert c["data-single"] == "1" and int(c["data-n"]) == min(1, len(x))
            assert c["data-lo"] == "nan" and "n = 1" in c["text"] or not len(x)
            x = x[:1]
        else:
            assert int(c["data-n"]) == len(x)
        if not len(x):
            assert c["text"].strip().startswith("–")
            continue
        if np.isinf(x).any():
            assert c["data-mean"] == "inf" and ("never" in c["text"] or "∞" in c["text"])
            continue
        mean, lo, hi, n = expected_ci(x)
        assert float(c["data-mean"]) == pytest.approx(mean, rel=1e-12, abs=1e-300)
        assert c["text"].strip().startswith(f"{mean:.4g}" if mean != 0 else "0")
        if math.isfinite(lo):
            assert float(c["data-lo"]) == pytest.approx(lo, rel=1e-12)
            assert float(c["data-hi"]) == pytest.approx(hi, rel=1e-12)
            assert lo <= mean <= hi
            assert f"[{lo:.3g}, {hi:.3g}]" in c["text"]
            checked_ci += 1
        else:
            assert c["data-lo"] == "nan"
    assert checked_ci >= 9, "the random disturbance should make some CIs non-trivial"
    assert "± 0" not in html  # no CI over copies


@pytest.mark.xdist_group("s3")
def test_best_mark_is_on_the_lowest_mean(sweep3):
    df = pd.read_parquet(sweep3 / "metrics.parquet")
    html = (sweep3 / "report.html").read_text()
    ids = scenario_ids(html)
    cells = [c for c in parse_cells(html) if c["table"].startswith("cmp-")]
    ok = df[df["status"].isin(["ok", "lost"])]
    for scen, slug in ids.items():
        means = ok[ok["disturbance"] == scen].groupby("controller")[list(TABLE_METRICS)].mean()
        for m in TABLE_METRICS:
            col = means[m].replace([np.inf, -np.inf], np.nan).dropna()
            marked = {c["data-controller"] for c in cells
                      if c["table"] == f"cmp-{slug}" and c["data-metric"] == m and c["data-best"] == "1"}
            if col.empty:
                assert not marked
                continue
            low = col.min()
            expected = set(col[col - low <= 1e-12 * max(1.0, abs(low))].index)
            assert marked == expected, (scen, m)
            for c in cells:
                if c["table"] == f"cmp-{slug}" and c["data-metric"] == m:
                    assert ("★" in c["text"]) == (c["data-best"] == "1")


@pytest.mark.xdist_group("s3")
def test_wilcoxon_against_paper_matches_scipy(sweep3):
    df = pd.read_parquet(sweep3 / "metrics.parquet")
    html = (sweep3 / "report.html").read_text()
    ids = scenario_ids(html)
    assert not [c for c in parse_cells(html) if c["table"] == f"tests-{ids['none']}"], "copies are never tested"
    assert "Deterministic scenario" in html
    slug = ids["random"]
    cells = [c for c in parse_cells(html) if c["table"] == f"tests-{slug}"]
    assert {c["data-controller"] for c in cells} == {"no_adapt", "classic_smc"}
    assert {c["data-metric"] for c in cells} == set(TEST_METRICS)
    rnd = df[(df["disturbance"] == "random") & (df["status"] == "ok")]
    ref = rnd[rnd["controller"] == "paper"].set_index("seed")
    compared, family = 0, []
    for c in cells:
        other = rnd[rnd["controller"] == c["data-controller"]].set_index("seed")
        m = c["data-metric"]
        seeds = sorted(s for s in set(ref.index) & set(other.index)
                       if np.isfinite(ref.at[s, m]) and np.isfinite(other.at[s, m]))
        assert int(c["data-n"]) == len(seeds)
        if len(seeds) < 3:
            continue
        x = other.loc[seeds, m].to_numpy(float)
        y = ref.loc[seeds, m].to_numpy(float)
        d = x - y
        assert float(c["data-median-diff"]) == pytest.approx(np.median(d), rel=1e-12, abs=1e-300)
        if not np.any(d != 0):
            assert c["data-p"] == "nan"  # nothing to rank: not a test
            continue
        p = stats.wilcoxon(x, y).pvalue
        assert float(c["data-p"]) == pytest.approx(p, rel=1e-12)
        assert f"p = {p:.3g}" in c["text"]
        nz = d[d != 0]
        r = stats.rankdata(np.abs(nz))
        rb = (r[nz > 0].sum() - r[nz < 0].sum()) / r.sum()
        assert float(c["data-r"]) == pytest.approx(rb, abs=1e-12)
        family.append((c, p))
        compared += 1
    assert compared >= 8
    # Holm over the report's family (here: the random scenario's tests only)
    for (c, _), adj in zip(family, holm_by_hand([p for _, p in family])):
        assert float(c["data-p-holm"]) == pytest.approx(adj, rel=1e-12)
    assert f"Family of tests: {len(family)} paired Wilcoxon tests" in htmllib.unescape(html)
    # 3 seeds cannot give p < 0.05: the report says so in words
    assert "Too few seeds for a significant result" in html


@pytest.mark.xdist_group("s3")
def test_worst_case_cvar(sweep3):
    df = pd.read_parquet(sweep3 / "metrics.parquet")
    html = (sweep3 / "report.html").read_text()
    slug = scenario_ids(html)["random"]
    cells = [c for c in parse_cells(html) if c["table"] == f"worst-{slug}"]
    assert len(cells) == 3 * len(TABLE_METRICS)
    rows = re.findall(r'<table class="sortable metrics worst" id="worst-' + re.escape(slug) + r'">(.*?)</table>',
                      html, re.S)[0]
    order = re.findall(r'<tr data-controller="([^"]+)">', rows)
    for i, c in enumerate(cells):
        ctrl = order[i // len(TABLE_METRICS)]
        m = c["data-metric"]
        x = df[(df["disturbance"] == "random") & (df["controller"] == ctrl)][m].to_numpy(float)
        x = x[~np.isnan(x)]
        # 3 seeds: the upper 10 % tail is the worst seed
        if not len(x):
            assert c["data-value"] == "nan"
            continue
        assert num(c["data-value"]) == pytest.approx(np.max(x), rel=1e-12)


@pytest.mark.xdist_group("report-small")
def test_too_few_seeds_is_said_plainly(small):
    html = (small / "report.html").read_text()
    assert "Too few seeds for a test" in html
    slug = scenario_ids(html)["divergence_limit=10000"]
    cells = [c for c in parse_cells(html) if c["table"] == f"tests-{slug}"]
    assert sum(c["data-n"] == "2" for c in cells) >= 4
    for c in parse_cells(html):
        if c["table"].startswith("tests-"):  # no p-value anywhere; each cell says why
            assert c["data-p"] == "nan"
            n = int(c["data-n"])
            if n:
                assert f"too few seeds (n = {n})" in c["text"]
            else:  # n/a metric, or both diverged on every seed: ties, not a sample
                assert "no pairs" in c["text"] or "all tied at ∞" in c["text"]
    assert "too few seeds" in pdf_text(small / "report.pdf").lower()


# --------------------------------------------------------------------------- determinism, PDF
@pytest.mark.xdist_group("report-small")
def test_rendering_twice_gives_the_same_bytes(small):
    before = {n: (small / n).read_bytes() for n in ("report.html", "report.pdf")}
    figs = {p.name: p.read_bytes() for p in (small / "report_figures").iterdir()}
    out = render_report(small)
    assert out["html"] == small / "report.html" and out["pdf"] == small / "report.pdf"
    for n, data in before.items():
        assert (small / n).read_bytes() == data, f"{n} differs between two renders"
    assert {p.name: p.read_bytes() for p in (small / "report_figures").iterdir()} == figs


@pytest.mark.xdist_group("report-small")
def test_worker_processes_draw_the_same_figures(small, tmp_path, monkeypatch):
    """The per-run figures drawn in worker processes and in this one are byte-identical."""
    pages = {}
    for jobs in ("1", "2"):
        monkeypatch.setenv("WMR_EXP_REPORT_JOBS", jobs)
        out = render_report(small, tmp_path / f"jobs{jobs}", pdf=False)
        assert out["pdf"] is None
        pages[jobs] = out["html"].read_bytes()
    assert pages["1"] == pages["2"] == (small / "report.html").read_bytes()


@pytest.mark.xdist_group("s3")
def test_pdf_text_pages_and_numbers(sweep3):
    text = pdf_text(sweep3 / "report.pdf")
    flat = " ".join(text.split())
    for title in SECTION_TITLES:
        assert title in flat, title
    n_pages = len(__import__("pypdf").PdfReader(str(sweep3 / "report.pdf")).pages)
    assert n_pages > 3 and f"page 1 of {n_pages}" in flat and f"page {n_pages} of {n_pages}" in flat
    df = pd.read_parquet(sweep3 / "metrics.parquet")
    ok = df[(df["status"] == "ok") & (df["disturbance"] == "random")]
    for ctrl in ("paper", "classic_smc"):
        for m in ("iae_pos_post", "chatter_rms", "control_effort"):
            mean = ok.loc[ok["controller"] == ctrl, m].mean()
            assert f"{mean:.4g}" in flat, (ctrl, m, f"{mean:.4g}")
    # the body's figures are in the PDF (images); the per-run figures of appendix A are in report.html, and the
    # PDF says so where they would be
    raw = (sweep3 / "report.pdf").read_bytes()
    assert raw.count(b"/Subtype /Image") + raw.count(b"/Subtype/Image") >= 4
    assert flat.count("are in report.html and report_figures/") == len(scenario_ids((sweep3 / "report.html").read_text()))
    assert b"/Subtype /Form" in raw or b"/Subtype/Form" in raw


@pytest.mark.xdist_group("s3")
@pytest.mark.skipif(PDFTOPPM is None, reason="pdftoppm (Debian poppler-utils) is not installed; make sysdeps")
def test_pdf_pages_render_to_images(sweep3, tmp_path):
    subprocess.run([PDFTOPPM, "-r", "50", "-png", "-f", "1", "-l", "4", str(sweep3 / "report.pdf"),
                    str(tmp_path / "page")], check=True, timeout=120)
    pages = sorted(tmp_path.glob("page-*.png"))
    assert len(pages) == 4
    for p in pages:
        assert not_blank(p) > 5, f"{p.name} looks blank"


# --------------------------------------------------------------------------- the browser
@pytest.mark.xdist_group("s3")
@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (Debian package chromium; make sysdeps)")
def test_html_in_headless_chromium(sweep3, tmp_path):
    html = sweep3 / "report.html"
    shots = {}
    for name, size in (("laptop", "1366,2200"), ("phone", "390,2400")):
        shots[name] = tmp_path / f"{name}.png"
        proc = chromium([f"--screenshot={shots[name]}", f"--window-size={size}", html.as_uri()], tmp_path)
        assert shots[name].is_file(), proc.stderr[-2000:]
        assert not console_lines(proc.stderr), console_lines(proc.stderr)
        assert not_blank(shots[name]) > 5
    # the page's script ran without errors and sorts a table (#sort=TABLE:COLUMN[:desc] sorts on load)
    slug = scenario_ids(html.read_text())["random"]
    proc = chromium(["--dump-dom", f"{html.as_uri()}#sort=cmp-{slug}:2:desc"], tmp_path)
    assert not console_lines(proc.stderr), console_lines(proc.stderr)
    table = re.search(r'<table class="sortable metrics cmp" id="cmp-' + re.escape(slug) + r'".*?</table>',
                      proc.stdout, re.S).group(0)
    assert 'aria-sort="descending"' in table
    order = re.findall(r'<tr data-controller="([^"]+)">', table)
    df = pd.read_parquet(sweep3 / "metrics.parquet")
    ok = df[(df["status"] == "ok") & (df["disturbance"] == "random")]
    expected = list(ok.groupby("controller")["iae_pos_post"].mean().sort_values(ascending=False).index)
    assert order == expected


@pytest.mark.xdist_group("s3")
def test_html_is_self_contained(sweep3):
    html = (sweep3 / "report.html").read_text()
    assert 'name="viewport"' in html
    # nothing fetched from elsewhere: figures inline, no external scripts or styles
    assert not re.search(r'<(img|script|link)[^>]+(src|href)="(?!data:|#)', html)
    assert html.count('src="data:image/svg+xml;base64,') + html.count('src="data:image/png;base64,') >= 10
    assert "<script>" in html and "table.sortable" in html


# --------------------------------------------------------------------------- failures
@pytest.mark.xdist_group("report-small")
def test_failed_diverged_and_unreadable_runs_are_shown(small):
    df = pd.read_parquet(small / "metrics.parquet")
    assert sorted(df["status"]) == ["diverged"] * 3 + ["failed"] + ["ok"] * 4
    failed = df[df["status"] == "failed"].iloc[0]
    assert "IsADirectoryError" in failed["error"]
    # the render did not abort on the unreadable series, and said which it was
    problems = eval((small / "first-render.txt").read_text())  # noqa: S307 - our own repr of a list of dicts
    assert [(p["file"].split("/")[-1], "corrupt" in p["reason"]) for p in problems] == [("timeseries.parquet", True)]
    assert "no_adapt" in problems[0]["run_dir"] and "seed=0" in problems[0]["run_dir"]
    html = (small / "report.html").read_text()
    bad = re.search(r'<table class="sortable" id="bad-runs">(.*?)</table>', html, re.S).group(1)
    assert bad.count('<tr class="diverged">') == 3 and bad.count('<tr class="failed">') == 1
    assert "IsADirectoryError" in bad and bad.count("diverged at t = ") == 3
    table = re.search(r'<table class="sortable" id="problems">(.*?)</table>', html, re.S).group(1)
    assert "no_adapt" in table and "seed=0" in table and "corrupt" in table
    assert "Series unreadable, left out" in html
    # the figures of that scenario fall back to the next seed of no_adapt
    slug = scenario_ids(html)["divergence_limit=10000"]
    assert (small / "report_figures" / f"{slug}-xy.png").is_file()
    assert "seeds paper: 0, no_adapt: 1" in html
    # diverged runs are drawn up to where they stopped
    assert (small / "report_figures" / f"{scenario_ids(html)['divergence_limit=3.05']}-err.png").is_file()
    text = " ".join(pdf_text(small / "report.pdf").split())
    assert "failed" in text and "diverged at t =" in text and "corrupt" in text


@pytest.mark.parametrize("case", ["no folder", "missing", "empty", "corrupt"])
def test_bad_input_names_the_file_in_one_line(tmp_path, case):
    d = tmp_path / "sweep"
    if case != "no folder":
        d.mkdir()
    if case == "empty":
        (d / "metrics.parquet").write_bytes(b"")
    if case == "corrupt":
        (d / "metrics.parquet").write_bytes(b"PAR1 garbage garbage")
    with pytest.raises(ReportInputError) as exc:
        render_report(d)
    msg = str(exc.value)
    assert "\n" not in msg and str(d) in msg
    if case != "no folder":
        assert "metrics.parquet" in msg
    assert {"no folder": "no such sweep folder", "missing": "missing", "empty": "empty",
            "corrupt": "corrupt"}[case] in msg


def test_cli_exit_code_for_bad_input(tmp_path):
    (tmp_path / "metrics.parquet").write_bytes(b"not parquet")
    proc = report_cli(tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "metrics.parquet" in lines[0] and "corrupt" in lines[0]


