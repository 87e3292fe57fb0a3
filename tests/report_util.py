"""Helpers for the report tests: sweeps made once per session, poppler and headless Chromium."""

from __future__ import annotations

import fcntl
import html as htmllib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
PDFTOTEXT = shutil.which("pdftotext")
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (make sysdeps)")
needs_poppler = pytest.mark.skipif(PDFTOTEXT is None, reason="pdftotext (poppler-utils) is not installed (make sysdeps)")


def cli(*args, timeout=900):
    proc = subprocess.run([sys.executable, "-m", "wmr_exp", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout)
    assert proc.returncode == 0, f"exit {proc.returncode}\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    return proc


def make_sweep(path: Path, *overrides) -> Path:
    """A multirun through the real CLI, without its report (the tests render it)."""
    cli("-m", *overrides, f"hydra.sweep.dir={path}", "hydra/launcher=basic", "sweep.report=false")
    assert (path / "metrics.parquet").is_file(), "the sweep did not write metrics.parquet"
    return path


def build_sweep3(d: Path) -> None:
    """3 controllers x 2 disturbances x 3 seeds, 3 s runs, the report rendered: the session's
    ``shared(..., "s3", build_sweep3)`` of tests/test_report.py and tests/test_workbench.py."""
    from wmr_exp.report import render_report

    make_sweep(d, "controller=paper,no_adapt,classic_smc", "disturbance=none,random", "seed=0,1,2", "sim.duration=3",
               "metrics.t_transient=1")
    assert not (d / "report.html").exists(), "sweep.report=false must not render the report"
    render_report(d)


def build_paper(d: Path) -> None:
    """The paper sweep as it ships (``+sweep=paper``), its report rendered by the sweep itself when it
    ends: the session's ``shared(..., "paper", build_paper)`` of tests/test_report.py and
    tests/test_report_look.py."""
    cli("+sweep=paper", f"hydra.sweep.dir={d}", "hydra/launcher=basic")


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


def pdf_pages(pdf: Path) -> list[str]:
    """The text of each page (poppler's pdftotext in content-stream order: a table cell's lines stay
    together), whitespace collapsed."""
    out = subprocess.run([PDFTOTEXT, "-raw", "-enc", "UTF-8", str(pdf), "-"], capture_output=True, text=True, timeout=120,
                         check=True).stdout
    pages = out.split("\f")
    if pages and not pages[-1].strip():
        pages = pages[:-1]
    return [" ".join(p.split()) for p in pages]


def pdf_words(pdf: Path) -> list[list[tuple[str, float, float, float, float]]]:
    """Per page, every word with its box (``pdftotext -bbox``)."""
    out = subprocess.run([PDFTOTEXT, "-bbox", "-enc", "UTF-8", str(pdf), "-"], capture_output=True, text=True,
                         timeout=120, check=True).stdout
    pages = []
    for page in re.findall(r"<page[^>]*>(.*?)</page>", out, re.S):
        words = []
        for m in re.finditer(r'<word xMin="([\d.]+)" yMin="([\d.]+)" xMax="([\d.]+)" yMax="([\d.]+)">(.*?)</word>',
                             page):
            words.append((htmlunescape(m.group(5)), *(float(m.group(i)) for i in range(1, 5))))
        pages.append(words)
    return pages


def htmlunescape(s: str) -> str:
    return htmllib.unescape(s)


def body_pages(pages: list[str]) -> int:
    """Pages before the one the appendices start on."""
    for i, text in enumerate(pages):
        if text.startswith("Appendices ") or " Appendices A: per scenario" in text:
            return i
    raise AssertionError("no page starts the appendices")


def chromium(args: list[str], tmp: Path, timeout=180) -> subprocess.CompletedProcess:
    base = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--disable-dev-shm-usage", "--hide-scrollbars", f"--user-data-dir={tmp / 'chromium-profile'}",
            "--run-all-compositor-stages-before-draw", "--virtual-time-budget=10000"]
    return subprocess.run(base + args, capture_output=True, text=True, timeout=timeout)


MEASURE = """
<script>
window.addEventListener('load', function () {
  var out = {figures: [], claims: null, lead: null, firstSection: null};
  var t = document.getElementById('claims-table');
  if (t) { var r = t.getBoundingClientRect(); out.claims = {top: r.top + window.scrollY, bottom: r.bottom + window.scrollY}; }
  var l = document.getElementById('lead-table');
  if (l) { var q = l.getBoundingClientRect(); out.lead = {top: q.top + window.scrollY, bottom: q.bottom + window.scrollY}; }
  var s = document.querySelector('main > section');
  if (s) { out.firstSection = s.id; }
  document.querySelectorAll('figure[data-axes]').forEach(function (f) {
    out.figures.push({id: f.id, number: f.getAttribute('data-number'), axes: JSON.parse(f.getAttribute('data-axes')),
                      overlaps: JSON.parse(f.getAttribute('data-overlaps') || '[]'),
                      caption: f.querySelector('figcaption') ? f.querySelector('figcaption').textContent : ''});
  });
  var pre = document.createElement('pre'); pre.id = 'wmr-measure'; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


def measure_in_chromium(html_path: Path, tmp: Path, width: int = 1366) -> dict:
    """Open a copy of the report with a measuring script in headless Chromium; its findings as a dict
    (the claims and lead tables' positions, the first section, every figure's axis metadata, as the browser
    parsed them)."""
    page = tmp / "measured.html"
    page.write_text(html_path.read_text(encoding="utf-8").replace("</body>", MEASURE + "</body>"), encoding="utf-8")
    proc = chromium([f"--window-size={width},900", "--dump-dom", page.as_uri()], tmp)
    m = re.search(r'<pre id="wmr-measure">(.*?)</pre>', proc.stdout, re.S)
    assert m, f"the measuring script did not run\n{proc.stderr[-2000:]}"
    return json.loads(htmllib.unescape(m.group(1)))


def print_html_to_pdf(html_path: Path, tmp: Path) -> Path:
    """Chromium's own print of the HTML (A4 from the print CSS)."""
    out = tmp / "chromium-print.pdf"
    proc = chromium(["--no-pdf-header-footer", f"--print-to-pdf={out}", html_path.as_uri()], tmp)
    assert out.is_file(), proc.stderr[-2000:]
    return out
