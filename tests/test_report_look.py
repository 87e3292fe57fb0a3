"""The report's look and its first page (issue 11), checked on real sweeps made through the CLI.

* a small version of the default sweep (``+sweep=disturbance``, two seeds, 8 s): page 1 of the PDF
  (poppler) and of the HTML (headless Chromium, printed and measured) leads with the reference's
  comparison and the ranking, has the Kaplan–Meier curves and the log-rank tests, and the claims
  with both verdicts and their causes; the PDF body is at most 12 pages, every gain and scenario parameter of the
  sweep is in the PDF text, no two words of a page overlap, every figure's axes show its
  data within a margin and no figure shows an identically zero signal;
* a sweep where ``paper`` diverges (40 s): the diverged run is drawn, marked and does not set
  the axes, and the findings state its divergence time from ``metrics.parquet``;
* the paper sweep: Fig. 8's verdict is ``not reproduced`` while ξ̂ still grow, with the rate.

Expected values are computed here from the sweep's files (metrics.parquet, the runs' configs
and series), not taken from the report's code.
"""

from __future__ import annotations

import html as htmllib
import math
import re
from fractions import Fraction

import numpy as np
import pandas as pd
import pytest
import yaml

from report_util import (body_pages, build_paper, make_sweep, measure_in_chromium, needs_chromium, needs_poppler,
                         pdf_pages, pdf_words, print_html_to_pdf, shared)
from wmr_exp.report import render_report

MAX_BODY_PAGES = 12
SPAN_TOL = 1.25      # an axis may span at most this times its data (the report pads 5 % a side)
CLAIM_SOURCES = ("Theorem 1", "Theorem 2, Figs. 3–4", "Fig. 5", "Fig. 6", "Fig. 8", "Remark 2, (31)–(33)",
                 "Abstract, section 6")
VERDICTS = ("not reproduced", "reproduced", "not tested here")
SCENARIO_NODES = ("trajectory", "disturbance", "plant", "sim", "scenario", "metrics")


# --------------------------------------------------------------------------- sweeps
def _default_small(d):
    # without the verdicts' extra runs (tests/test_verdict_runs.py runs them): the paper's-setup column says "not run"
    make_sweep(d, "+sweep=disturbance", "seed=0,1", "sim.duration=8", "report.verdict_runs=false")
    render_report(d)


def _diverging(d):
    make_sweep(d, "controller=paper,classic_smc", "disturbance=none", "seed=0", "sim.duration=40")
    render_report(d)


GROUPS = {"default_small": "look-default", "diverging": "look-diverging", "paper": "paper"}


def on(*names):
    """Sweep names as parameters, each on the xdist worker that builds that sweep (conftest.py)."""
    return [pytest.param(n, marks=pytest.mark.xdist_group(GROUPS[n])) for n in names]


@pytest.fixture(scope="module")
def default_small(tmp_path_factory):
    return shared(tmp_path_factory, "look-default", _default_small)


@pytest.fixture(scope="module")
def diverging(tmp_path_factory):
    return shared(tmp_path_factory, "look-diverging", _diverging)


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    return shared(tmp_path_factory, "paper", build_paper)  # with tests/test_report.py


# --------------------------------------------------------------------------- helpers
def configs_by(sweep, column: str) -> dict[str, dict]:
    """One resolved config per value of ``column`` (the first run with it)."""
    df = pd.read_parquet(sweep / "metrics.parquet")
    out = {}
    for value, g in df.groupby(column, sort=False):
        out[str(value)] = yaml.safe_load((sweep / g["run_dir"].iloc[0] / "config.yaml").read_text())
    return out


def leaves(node, prefix=""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaves(v, f"{prefix}{k}.")
    else:
        yield prefix[:-1], node


def number_forms(v) -> list[str]:
    """How a number may be printed: 4 significant digits, or a small fraction (4/3)."""
    if isinstance(v, bool) or v is None:
        return [str(v).lower() if v is not None else "null"]
    if isinstance(v, int):
        return [str(v)]
    if isinstance(v, float):
        forms = ["0" if v == 0 else f"{v:.4g}"]
        f = Fraction(v).limit_denominator(12)
        if f.denominator > 1 and abs(float(f) - v) < 1e-12:
            forms.append(f"{f.numerator}/{f.denominator}")
        return forms
    if isinstance(v, list):
        out = []
        for pick in (0, -1):  # every element in decimals, or every one as its fraction
            inner = ", ".join(number_forms(x)[pick] for x in v)
            out += [f"[{inner}]", f"({inner})"]
        return out
    return [str(v)]


def check_axes(fig: dict) -> list[str]:
    """What is wrong with one figure's axes: limits not containing the shown data, spanning far more than
    it, or a panel of an identically zero signal."""
    problems = []
    for a in fig["axes"]:
        for dim in "xy":
            lim, data, scale = sorted(a[f"{dim}lim"]), a[f"{dim}data"], a[f"{dim}scale"]
            f = math.log10 if scale == "log" else (lambda v: v)
            l0, l1, d0, d1 = f(lim[0]), f(lim[1]), f(data[0]), f(data[1])
            span, dspan = l1 - l0, d1 - d0
            eps = 1e-9 * max(abs(l0), abs(l1), 1e-300)
            if not (l0 <= d0 + eps and l1 >= d1 - eps):
                problems.append(f"{fig['id']} {a['ylabel']!r}: {dim} limits {lim} cut the data {data}")
            allowed = SPAN_TOL * dspan if dspan > 0 else 0.2 * max(abs(d0), abs(d1), 1e-12 if scale != "log" else 1)
            if span > allowed + eps:
                problems.append(f"{fig['id']} {a['ylabel']!r}: {dim} limits {lim} span more than {SPAN_TOL}× the "
                                f"data {data}")
        if a["ydata"] == [0.0, 0.0]:
            problems.append(f"{fig['id']} {a['ylabel']!r}: an identically zero signal")
    return problems


def figures_in_html(html: str) -> list[dict]:
    """The figures' metadata as the page holds it (the same parse as the browser test, without a browser)."""
    import json

    out = []
    for m in re.finditer(r'<figure [^>]*id="([^"]+)" data-number="([^"]*)" data-axes="([^"]*)" '
                         r'data-overlaps="([^"]*)"', html):
        out.append({"id": m.group(1), "number": m.group(2), "axes": json.loads(htmllib.unescape(m.group(3))),
                    "overlaps": json.loads(htmllib.unescape(m.group(4)))})
    return out


# --------------------------------------------------------------------------- page 1 and the body
@needs_poppler
@pytest.mark.parametrize("name", on("default_small", "paper"))
def test_page_one_leads_with_the_reference_ranking_survival_and_the_claims(name, request):
    sweep = request.getfixturevalue(name)
    pages = pdf_pages(sweep / "report.pdf")
    first = pages[0]
    df = pd.read_parquet(sweep / "metrics.parquet")
    ref = "paper"
    # the reference's comparison leads: the section, Table 1 with a row per controller
    assert first.index(f"1. {ref} against every other controller") < first.index("Table 1.")
    for c in df["controller"].unique():
        assert c in first
    # the ranking (Friedman, the CD diagram) and the Kaplan–Meier curves with the log-rank tests
    assert "Ranked on iae_pos_post" in first and "Figure 1. Average ranks and critical differences." in first
    if df["controller"].nunique() >= 3:   # Friedman's test needs three controllers
        assert "Friedman" in first
    assert "Figure 2. Kaplan–Meier" in first and "log-rank" in first
    assert "while both run" in first
    # the claims: both verdicts and the cause column, every claim with its verdict on page 1
    assert "Table 2." in first and "paper's setup" in first and "this sweep" in first and "cause" in first
    for src in CLAIM_SOURCES:  # (a cell may wrap after a dash)
        assert src.replace(" ", "") in first.replace(" ", ""), src
    n_verdicts = len(re.findall(r"\bnot reproduced\b|\breproduced\b|\bnot tested here\b", first))
    assert n_verdicts >= len(CLAIM_SOURCES)
    html = (sweep / "report.html").read_text()
    rows = re.findall(r'<tr data-claim="([^"]+)" data-verdict="([^"]+)" data-setup="([^"]+)">', html)
    assert len(rows) == len(CLAIM_SOURCES) and all(v in VERDICTS for _, v, _ in rows)
    assert all(s in (*VERDICTS, "not run") for _, _, s in rows)


@pytest.mark.xdist_group("look-default")
@needs_poppler
def test_body_is_at_most_twelve_pages(default_small):
    pages = pdf_pages(default_small / "report.pdf")
    body = body_pages(pages)
    assert 1 <= body <= MAX_BODY_PAGES, f"the body has {body} pages"
    assert f"page 1 of {len(pages)}" in pages[0]
    # the per-scenario detail is in the appendices, after the body
    assert not any("A.1 Scenario:" in p for p in pages[:body])
    assert any("A.1 Scenario:" in p for p in pages[body:])


@needs_chromium
@needs_poppler
@pytest.mark.parametrize("name", on("default_small", "paper"))
def test_page_one_of_the_html(name, request, tmp_path):
    sweep = request.getfixturevalue(name)
    m = measure_in_chromium(sweep / "report.html", tmp_path)
    assert m["firstSection"] == "lead"
    assert m["lead"] and m["lead"]["top"] < 700, m["lead"]   # under the title and the lead sentences
    printed = pdf_pages(print_html_to_pdf(sweep / "report.html", tmp_path))
    assert "1. paper against every other controller" in printed[0]


@needs_chromium
@pytest.mark.parametrize("name", on("default_small", "diverging", "paper"))
def test_axes_show_the_kept_runs_within_a_margin(name, request, tmp_path):
    """In the browser's view of the page: every figure's axis limits contain the data of the runs that
    kept tracking and span at most SPAN_TOL times it; no panel of a zero signal; no overlapping text."""
    sweep = request.getfixturevalue(name)
    m = measure_in_chromium(sweep / "report.html", tmp_path)
    figs = m["figures"]
    assert figs, "no figure with axis metadata"
    assert sum(len(f["axes"]) for f in figs) >= 2 * len(figs) // 2
    problems = [p for f in figs for p in check_axes(f)]
    assert not problems, "\n".join(problems[:20])
    overlapping = [(f["id"], f["overlaps"]) for f in figs if f["overlaps"]]
    assert not overlapping, overlapping[:10]
    # numbered in page order, each once
    nums = [int(f["number"].split()[1]) for f in figs]
    assert nums == sorted(nums) and len(set(nums)) == len(nums)


def test_axis_check_catches_a_blown_up_axis():
    """The check above fails on the case issue 11 describes (one run rescaling the others' axes)."""
    fig = {"id": "x", "axes": [{"ylabel": "y", "xlim": [0, 20], "xdata": [0, 20], "xscale": "linear",
                                "ylim": [-1e9, 1e9], "ydata": [-0.5, 1.2], "yscale": "linear"}]}
    assert check_axes(fig)
    fig["axes"][0]["ylim"] = [-0.585, 1.285]
    assert not check_axes(fig)
    fig["axes"][0].update(ylim=[-0.1, 0.1], ydata=[0.0, 0.0])
    assert any("zero" in p for p in check_axes(fig))


@pytest.mark.xdist_group("look-default")
@needs_poppler
def test_no_two_words_of_a_page_overlap(default_small):
    """Labels that never overlap: every word box of the PDF (tables, captions, the vector figures' text)."""
    bad = []
    for no, words in enumerate(pdf_words(default_small / "report.pdf"), start=1):
        boxes = np.array([w[1:] for w in words]) if words else np.zeros((0, 4))
        for i in range(len(words)):
            x0, y0, x1, y1 = boxes[i]
            later = boxes[i + 1:]
            ix = np.minimum(x1, later[:, 2]) - np.maximum(x0, later[:, 0])
            iy = np.minimum(y1, later[:, 3]) - np.maximum(y0, later[:, 1])
            area = np.minimum((x1 - x0) * (y1 - y0), (later[:, 2] - later[:, 0]) * (later[:, 3] - later[:, 1]))
            # more than 5 % of the smaller box: a cell's text running into the next (measured: 14 %); accents
            # that touch the line above (ξ̂) share an edge, 0 %
            hit = np.flatnonzero((ix > 0) & (iy > 0) & (ix * iy > 0.05 * np.maximum(area, 1e-9)))
            bad += [(no, words[i][0], words[i + 1 + j][0]) for j in hit]
    assert not bad, bad[:20]


# --------------------------------------------------------------------------- every parameter in the PDF
@pytest.mark.xdist_group("look-default")
@needs_poppler
def test_every_gain_and_scenario_parameter_is_in_the_pdf_text(default_small):
    text = " ".join(pdf_pages(default_small / "report.pdf"))
    missing = []
    for name, cfg in configs_by(default_small, "controller").items():
        for loop in ("outer", "inner"):
            for key, v in leaves(cfg["controller"][loop]):
                if key in ("kind",):
                    continue
                forms = number_forms(v)
                pat = rf"\b{re.escape(key)}(?: \(.{{1,16}}?\))? = (?:{'|'.join(map(re.escape, forms))})"
                if not re.search(pat, text):
                    missing.append(f"controller {name}: {loop}.{key} = {forms}")
    for name, cfg in configs_by(default_small, "disturbance").items():
        for node in SCENARIO_NODES:
            for key, v in leaves(cfg.get(node) or {}):
                leaf = key.split(".")[-1]
                if leaf == "kind":
                    continue
                forms = number_forms(v)
                pat = rf"\b{re.escape(leaf)}(?: \(.{{1,16}}?\))? [=∈] (?:{'|'.join(map(re.escape, forms))})"
                if not re.search(pat, text):
                    missing.append(f"scenario {name}: {node}.{key} = {forms}")
    assert not missing, "\n".join(missing[:30])


# --------------------------------------------------------------------------- diverged runs
def _series(sweep, controller):
    df = pd.read_parquet(sweep / "metrics.parquet")
    row = df[df["controller"] == controller].iloc[0]
    return row, pd.read_parquet(sweep / row["run_dir"] / "timeseries.parquet")


@pytest.mark.xdist_group("look-diverging")
def test_a_diverged_run_is_drawn_marked_and_does_not_set_the_axes(diverging):
    row, paper = _series(diverging, "paper")
    assert row["status"] == "diverged", "the paper's law should diverge within 40 s (issue 10)"
    _, smc = _series(diverging, "classic_smc")
    err = next(f for f in figures_in_html((diverging / "report.html").read_text()) if f["id"].endswith("-err"))
    checked = 0
    for a, col in zip(err["axes"], ("x_e", "y_e", "theta_e")):
        assert a["failed"] == 1 and set(a["series"]) == {"paper", "classic_smc"}
        lo, hi = sorted(a["ylim"])
        s = smc[col].to_numpy(float)
        assert hi - lo <= SPAN_TOL * (s.max() - s.min()) + 1e-9, (col, a["ylim"], s.min(), s.max())
        p = paper[col].to_numpy(float)
        p = p[np.isfinite(p)]
        if p.max() > hi or p.min() < lo:  # the blow-up is outside: it did not set the limits
            checked += 1
    assert checked >= 1, "the diverged run never left the axes: the test proves nothing"
    assert "paper (diverged at" in (diverging / "report.html").read_text()


@pytest.mark.xdist_group("look-diverging")
@needs_poppler
def test_findings_state_the_divergence_time(diverging):
    df = pd.read_parquet(diverging / "metrics.parquet")
    t = float(df.loc[df["controller"] == "paper", "t_diverge"].iloc[0])
    text = " ".join(pdf_pages(diverging / "report.pdf"))
    assert f"paper: diverged in 1 of 1 runs at t = {t:.3g} s" in text
    assert "classic_smc: no run diverged or was lost" in text


@pytest.mark.xdist_group("look-default")
def test_sliding_variables_are_compared_only_within_a_surface(default_small):
    surf = {}
    for name, cfg in configs_by(default_small, "controller").items():
        inner = cfg["controller"]["inner"]
        # super-twisting runs on classic SMC's linear surface s = mu_e + lambda int mu_e (its s_1, s_2)
        kind = "smc" if inner["kind"] == "super_twisting" else inner["kind"]
        keys = {"asmc": ("beta1", "beta2", "eps1", "eps2"), "smc": ("lam",)}.get(kind)
        surf[name] = (kind, tuple(inner[k] for k in keys)) if keys else None
    figs = [f for f in figures_in_html((default_small / "report.html").read_text()) if f["id"].endswith("-s")]
    assert figs
    for f in figs:
        for a in f["axes"]:
            kinds = {surf[c] for c in a["series"]}
            assert len(kinds) == 1 and None not in kinds, (f["id"], a["series"])


@pytest.mark.xdist_group("look-default")
def test_parting_finding_names_what_the_data_show(default_small):
    df = pd.read_parquet(default_small / "metrics.parquet")
    html = htmllib.unescape((default_small / "report.html").read_text())
    bad = df["status"].isin(["diverged", "lost"])
    share = bad.groupby([df["disturbance"], df["controller"]]).mean().unstack()
    expected = []
    for scen, row in share.iterrows():
        fail, hold = list(row[row >= 0.5].index), list(row[row == 0].index)
        if fail and hold:
            expected.append((scen, fail))
    block = re.search(r'<div class="finding" id="finding-parting">(.*?)</div>', html, re.S)
    if not expected:
        assert block is None
        return
    text = " ".join(block.group(1).split())
    for scen, fail in expected:
        assert f"{scen} [" in text or f"Under {scen}" in text, scen
        for c in fail:
            assert c in text


# --------------------------------------------------------------------------- the paper sweep
@pytest.mark.xdist_group("paper")
def test_fig8_is_not_reproduced_while_the_estimates_still_grow(paper):
    df = pd.read_parquet(paper / "metrics.parquet")
    ok = df[(df["controller"] == "paper") & (df["status"] == "ok")]
    assert (ok[["xi_0_rate", "xi_1_rate", "xi_2_rate"]].to_numpy(float) > 0).any(), \
        "ξ̂ should still grow in the paper's setup (issue 11)"
    html = htmllib.unescape((paper / "report.html").read_text())
    row = re.search(r'<tr data-claim="fig8" data-verdict="([^"]+)"[^>]*>(.*?)</tr>', html, re.S)
    assert row.group(1) == "not reproduced"
    number = re.sub(r"<[^>]+>", "", row.group(2))
    assert "still rising" in number
    # the rate quoted: each estimate's rise over the second half of the series (no onset, no failure here)
    # per second, the median over the runs where it moved by more than 1 % of its final value
    rates = {i: [] for i in range(3)}
    for rd in ok["run_dir"]:
        s = pd.read_parquet(paper / rd / "timeseries.parquet", columns=["t", "xi_0", "xi_1", "xi_2"])
        t = s["t"].to_numpy(float)
        w = t >= t[0] + 0.5 * (t[-1] + (t[1] - t[0]) - t[0])
        for i in range(3):
            x = s[f"xi_{i}"].to_numpy(float)[w]
            rise = x[-1] - x[0]
            if abs(rise) > 0.01 * abs(x[-1]):
                rates[i].append(rise / (t[w][-1] - t[w][0]))
    quoted = float(re.search(r"still rising at ([-\d.e+]+)", number).group(1))
    medians = [float(np.median(r)) for r in rates.values() if r]
    assert any(math.isclose(quoted, float(f"{m:.3g}"), rel_tol=1e-9) for m in medians), (quoted, medians)


@pytest.mark.xdist_group("paper")
@needs_poppler
def test_paper_figures_say_how_they_compare_with_the_paper(paper):
    text = " ".join(pdf_pages(paper / "report.pdf"))
    for cap in ("Fig. 3. Circular track tracking.", "Fig. 6. Adaptive control torque.", "Fig. 8. Adaptive gains."):
        assert cap in text
    assert "Verdict over the sweep (Fig. 8): not reproduced" in text


# --------------------------------------------------------------------------- the section hook
@pytest.mark.xdist_group("look-diverging")
def test_an_optional_section_is_included_and_can_name_gain_sources(diverging, tmp_path, monkeypatch):
    """A provider in SECTION_PROVIDERS (e.g. a tuning study) adds a section after the findings (before the
    departures; the setup tables are in appendix S) and the sources of gains it set; with none, the page is as
    before."""
    import shutil

    from wmr_exp.report import render as R

    templates = tmp_path / "templates"
    shutil.copytree(R.template_dir(), templates)
    (templates / "extra.html.j2").write_text('<section id="{{ section.id }}"><h2>{{ section.title }}</h2>'
                                             '<p>{{ section.number }}: {{ section.text }}</p></section>\n')
    monkeypatch.setenv(R.TEMPLATE_DIR_ENV, str(templates))

    def provider(sweep, number):
        return {"id": "tuning", "title": "Tuning protocol", "template": "extra.html.j2", "number": number("Table"),
                "text": f"{len(sweep.df)} runs", "gain_sources": {("smc", "lam"): "tuned here (test)"}}

    monkeypatch.setattr(R, "SECTION_PROVIDERS", [provider])
    html = R.render(diverging, tmp_path / "out", pdf=False)["html"].read_text()
    m = re.search(r'<section id="tuning"><h2>Tuning protocol</h2><p>Table (\d+): 2 runs</p></section>', html)
    ctrl = re.search(r'id="controller-table">\s*<caption><b>Table (\d+)\.</b>', html)
    assert m and ctrl and int(m.group(1)) < int(ctrl.group(1))   # numbered in page order
    assert html.index('id="findings"') < html.index('id="tuning"') < html.index('id="notes"') \
        < html.index('id="controller-table"')
    assert "lam (λ) = 5 1/s <span class=\"allowed\">[&gt; 0; search [0.1, 50], log]</span> <span class=\"muted\">" \
           "(tuned here (test))</span>" in html  # the unit and allowed values its dataclass declares


def test_overlap_detector_finds_texts_on_top_of_each_other():
    """What the figures' data-overlaps come from: texts drawn over each other are found, apart ones not,
    and ticks outside the view (matplotlib makes but does not draw them) are not counted."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from wmr_exp.report import figures as F

    with F.style():
        fig = F.new_figure(4, 3, margins=(0.6, 0.2, 0.3, 0.5))
        ax = fig.add_subplot()
        ax.set_xlim(0, 1)
        ax.set_xticks([0, 0.5, 1, 3])                      # 3 is outside the view: not drawn
        ax.text(0.2, 0.5, "2.01e+03", transform=ax.transAxes)
        ax.text(0.21, 0.5, "1.88e+03", transform=ax.transAxes)  # the heatmap labels issue 11 quotes
        ax.text(0.2, 0.1, "apart", transform=ax.transAxes)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        found = F.text_overlaps(fig, canvas.get_renderer())
    assert found == ["'2.01e+03' / '1.88e+03'"]
