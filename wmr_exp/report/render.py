"""Assemble the report: tables, figures, notes, provenance -> ``report.html`` and ``report.pdf``.

The HTML is one self-contained file (figures inline as data URIs, CSS and a few lines of JS
inline). The PDF is WeasyPrint's rendering of the same page with the print CSS (A4, page
numbers, vector figures); WeasyPrint reads the figures from ``report_figures/`` (the same
bytes) instead of parsing megabytes of base64. Nothing time-dependent goes in: rendering
twice gives the same bytes.
"""

from __future__ import annotations

import logging
import math
import os
import re
import time
from pathlib import Path

import jinja2
import markupsafe

from . import analysis as A
from . import both_running as BR
from . import comparisons as C
from . import figures as F
from . import gather as G
from . import improvement as IM
from . import jobs as J
from . import lead as LD
from . import overview_figs as O
from . import series_pass as SP
from . import verdict_runs as V
from ..experiment.io.run_files import atomic_write_bytes
from ..names import REPORT_HTML, REPORT_PDF
from .claims import evaluate as evaluate_claims
from .deadzone import deadzone_section
from .content import controller_configs, family_note, fmt, metric_headers, provenance, scenario_tables, summary
from .evidence import build as build_evidence
from .factorial import factorial_section
from .findings import Finding, failure_finding, parting_finding, significance_finding
from .headline import headline_tables, what_to_see
from .paper_tables import TABLES_DIR, paper_tables
from .load import Sweep, load_sweep
from .notes import notes
from .repairs import repair_section
from .scenario_figs import Look
from .sections import (MAX_FIGURE_SCENARIOS, Numbers, Pending, _axis_section, lead_figures, number_optional,
                       paired_tests, paper_section, scenario_jobs, section_slug, tuned_sources)
from .setup_tables import controller_table, loop_records, scenario_configs, scenario_table, surfaces
from .stats import ALPHA_CVAR, MIN_PAIRS, N_RESAMPLES, SIGNIFICANCE, TEST_METRICS
from .translation import translation_finding
from .tuning import tuning_section

TEMPLATE_DIR_ENV = "WMR_EXP_REPORT_TEMPLATES"
MAX_BODY_SCENARIOS = 16     # more scenarios than this: the headline tables move to the appendix
DOT_METRICS = ("iae_pos_post", "peak_err_post", "chatter_rms")
FIGURES_DIR = "report_figures"
PAPER_SWEEP = "paper"
PRINT_BAD_ROWS = 40         # runs that failed, and unreadable files, listed in the PDF (all of them in the HTML)
#: Optional report sections: each ``f(sweep, numbers) -> dict | None``; a dict has ``id``, ``title``,
#: ``template`` (a file in report_templates/ that the page includes) and any data that template reads
#: as ``section``. Appended by other parts of wmr_exp (e.g. a tuning study's protocol and fronts).
SECTION_PROVIDERS: list = []
#: Page 1's parts after the lead figures: each ``f(evidence, numbers) -> dict | None`` (a dict as above, its
#: ``figs`` numbered on page 1), shown when the sweep holds what it answers.
LEAD_SECTIONS = (repair_section, deadzone_section)


def build_context(sweep: Sweep) -> tuple[dict, list]:
    number = Numbers()
    ctrl_cfgs = controller_configs(sweep)
    scen_cfgs = scenario_configs(sweep)
    setup = scenario_table(sweep, scen_cfgs)
    ev = build_evidence(sweep, ctrl_cfgs, scen_cfgs, {r.name: r.short for r in setup["rows"]})
    horizon = ev.horizon
    # the verdicts' extra runs, when the sweep asks and they are missing: they run meanwhile
    launch = V.start(sweep.root, max([h for h in horizon.values() if h == h] or [math.nan]),
                     sweep.verdict_runs and sweep.claims)
    colors, dash = F.colors(sweep.controllers), F.dashes(sweep.controllers)
    look = Look(colors, dash, surfaces(ctrl_cfgs))
    jobs = scenario_jobs(sweep, look, ev.t_transient)
    pairs, windows = A.window_requests(sweep, horizon, ev.t_transient)
    reqs, left_out = G.bounded(G.requests(sweep.df, ev, windows))
    reqs, alias = SP.dedupe(sweep.root, reqs)
    f_cut = G.f_cut_of(scen_cfgs)
    chunks = SP.chunks(reqs, ev.t_transient, f_cut, ev.onset_window)
    # phase 0, the series pass, first; phase 1, the per-scenario figures, drawn while the PDF is made
    workers = J.Workers(str(sweep.root), chunks, jobs)
    try:
        # meanwhile, in this process: statistics, sweep-level figures, text
        a = A.analyse(sweep, horizon)
        with F.style():
            body_figs = lead_figures(a, sweep, colors, dash)
        series = SP.merge(workers.results(0), alias)
    except BaseException:
        workers.close()
        raise
    for p in series.problems:
        sweep.problem(p["run_dir"], p["file"], p["reason"])
    ev.xi, ev.run_facts = series.xi, series.facts
    A.add_windows(a, pairs, series.windows)
    problems = launch.wait()
    companions = G.companion_evidence(V.load(sweep.root)) if sweep.claims else {}
    G.companion_series(sweep.root, companions, ev.t_transient, f_cut)
    claims = (evaluate_claims(ev, companions.get("paper_setup"), companions.get("loops_dt")) if sweep.claims else [])
    by_key = {c.key: c for c in claims}

    findings = [failure_finding(ev)]
    part = parting_finding(ev)
    if part:
        findings.append(part)
    trans = translation_finding(ev)
    if trans:
        findings.append(trans)
    flips = LD.reversals(a)
    if flips:
        findings.append(Finding("both-running", "Failing often is not tracking worse",
                                f"Where {a.reference} loses the full-horizon test because it fails, but tracks better "
                                f"than the other controller while both still run (p_Holm < 0.05):", flips))
    axes = _axis_section(ev, number, colors, dash)
    tests = paired_tests(a.scen_stats)
    family = a.family
    findings.append(significance_finding(tests, family.size, SIGNIFICANCE, family_note(family)))

    body_headline = len(sweep.scenarios) <= MAX_BODY_SCENARIOS
    headline = headline_tables(a.scen_stats, sweep.controllers)
    controllers = {}
    tuning = tuning_section(sweep.root, sweep.df, sweep.controllers)
    factorial = factorial_section(sweep.df)

    with F.style():
        dots = O.fig_dots(a.scen_stats, sweep.controllers, list(DOT_METRICS), colors) if body_headline else None
    if dots is not None:
        dots.caption = ("Mean over seeds (open marker: a scenario whose seeds give one run) and 95 % CI of the "
                        "post-transient metrics, per scenario (log scales where the values span more than 30×); the "
                        "runs that diverged or were lost are not in the means (the headline tables count them). What "
                        "to see: the spread between controllers within each scenario row; rows are never pooled.")
    paper = paper_section(sweep, ev, by_key) if sweep.name == PAPER_SWEEP else {"figs": [], "note": ""}
    # numbers in the order the page shows them
    tables = {k: number("Table") for k in ("lead", "verdicts")}
    for f in body_figs["lead"]:
        f.number = number("Figure")
    lead_parts = [p for p in (f(ev, number) for f in LEAD_SECTIONS) if p]
    for p in lead_parts:
        for f in p.get("figs", []):
            f.number = number("Figure")
    ref_tables = C.reference_tables(a, TEST_METRICS)
    for t in ref_tables:
        t["number"] = number("Table")
    matrices = C.pair_matrices(a, TEST_METRICS)
    matrices_number = number("Table")
    ranking = C.ranking_table(a)
    ranking["number"] = number("Table")
    poi = C.poi_matrix(a, LD.primary(a))
    poi["number"] = number("Table")
    for f in body_figs["ranking"]:
        f.number = number("Figure")
    km = C.km_table(a, sweep.scenarios)
    km["number"] = number("Table")
    for f in body_figs["survival"]:
        f.number = number("Figure")
    tables["claims"] = number("Table")
    for ax in axes:
        ax["table"]["number"] = number("Table")
        for f in ax["figs"]:
            f.number = number("Figure")
    extra = [s for s in (p(sweep, number) for p in SECTION_PROVIDERS) if s]   # shown after the findings
    sources = {k: v for s in extra for k, v in (s.get("gain_sources") or {}).items()}
    controllers["rows"] = controller_table(sweep, ctrl_cfgs, sources, tuned_sources(tuning, ctrl_cfgs),
                                           loop_records(sweep))
    opt_figs = number_optional(tuning, factorial, number)
    for f in paper["figs"]:
        f.number = number("Figure")
    setup["number"] = number("Table")
    setup["body_rows"] = body_headline
    controllers["number"] = number("Table")
    for t in headline:
        t["number"] = number("Table")
        t["see"] = what_to_see(t)
    other_figs = [f for f in (dots,) if f is not None]
    for f in other_figs:
        f.number = number("Figure")

    sections = []
    for i, st in enumerate(a.scen_stats):
        sections.append({"name": st.name, "slug": section_slug(i, st.name), **scenario_tables(st, colors, family),
                         "figs": [], "fig_note": "", "table_numbers": [number("Table") for _ in range(3)]})
    if not setup["body_rows"]:
        setup["appendix_number"] = number("Table")
    ctx = {
        "title": LD.title(sweep, a),
        "running_title": LD.title(sweep, a, short=True),
        "name": sweep.name,
        "summary": summary(sweep),
        "lead": {"findings": LD.lead_findings(a, claims), "rows": LD.reference_rows(a), "primary": LD.primary(a),
                 "figs": body_figs["lead"], "number": tables["lead"], "sections": lead_parts},
        "verdicts": {"rows": LD.verdict_rows(claims), "number": tables["verdicts"], "problems": problems,
                     "companions": sorted(companions)},
        "ref_tables": ref_tables,
        "matrices": {"tables": matrices, "number": matrices_number},
        "ranking": ranking, "poi": poi, "km": km,
        "ranking_figs": body_figs["ranking"], "survival_figs": body_figs["survival"],
        "families": a.families, "left_out": left_out, "ci_stability": a.ci_stability,
        "claims": claims,
        "claims_number": tables["claims"],
        "show_claims": sweep.claims,
        "findings": findings,
        "axes": axes,
        "headline": headline,
        "body_headline": body_headline,
        "setup": setup,
        "controllers": controllers,
        "notes": notes(ev, ctrl_cfgs, scen_cfgs),
        "body_figs": other_figs,
        "sections": sections,
        "more_scenarios": max(0, len(sections) - MAX_FIGURE_SCENARIOS),
        "max_fig_scenarios": MAX_FIGURE_SCENARIOS,
        "metrics": metric_headers(),
        "test_metrics": metric_headers(TEST_METRICS),
        "family_note": family_note(family),
        "n_resamples": N_RESAMPLES,
        "n_boot": IM.N_BOOT,
        "paper": paper,
        "is_paper": sweep.name == PAPER_SWEEP,
        "extra_sections": extra,
        "problems": sweep.problems,
        "provenance": provenance(sweep),
        "reference": sweep.reference,
        "alpha": ALPHA_CVAR,
        "min_pairs": MIN_PAIRS,
        "scenario_keys": sweep.scenario_keys,
        "t_transient": ev.t_transient,
        "family": family,
        "margin": BR.MARGIN, "min_window": BR.MIN_WINDOW, "print_bad_rows": PRINT_BAD_ROWS,
    }
    ctx["tuning"], ctx["factorial"] = tuning, factorial
    ctx["paper_tables"] = paper_tables(headline, a, TEST_METRICS)   # written to tables/ (render)
    lead_figs = [f for p in lead_parts for f in p.get("figs", [])]
    body = (body_figs["lead"] + lead_figs + body_figs["ranking"] + body_figs["survival"]
            + [f for ax in axes for f in ax["figs"]] + other_figs + opt_figs + paper["figs"])
    return ctx, body, Pending(workers, jobs, sections, number, sweep)


def wbr(text) -> markupsafe.Markup:
    """Escaped text with line-break opportunities after , = _ [ (long scenario names in narrow cells)."""
    out = str(markupsafe.escape(str(text)))
    for ch in (",", "=", "_", "["):
        out = out.replace(ch, ch + "<wbr>")
    return markupsafe.Markup(out)


def template_dir() -> Path:
    env = os.environ.get(TEMPLATE_DIR_ENV)
    from ..paths import TEMPLATES_DIR

    return Path(env) if env else TEMPLATES_DIR


def environment() -> jinja2.Environment:
    d = template_dir()
    for name in ("report.html.j2", "report.css", "report.js"):
        if not (d / name).is_file():
            raise FileNotFoundError(f"{d / name}: report template missing (or set {TEMPLATE_DIR_ENV})")
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(d)), autoescape=jinja2.select_autoescape(["j2"]),
                             trim_blocks=True, lstrip_blocks=True, undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True)
    env.filters["fmt"] = fmt
    env.filters["wbr"] = wbr
    return env


def write_figures(out: Path, figs: list, prune: bool = True) -> None:
    """The figures as files too (SPEC §7); with ``prune``, files of earlier renders that are no longer used are
    removed."""
    d = out / FIGURES_DIR
    d.mkdir(parents=True, exist_ok=True)
    keep = set()
    for f in figs:
        for name, data in ((f.filename, f.data), (f.print_filename, f.print_data),
                           (f.vector_filename, getattr(f, "vector", None))):
            if data is None or name in keep:
                continue
            keep.add(name)
            path = d / name
            if not path.exists() or path.read_bytes() != data:
                atomic_write_bytes(path, data)
    if not prune:
        return
    for p in d.iterdir():
        if p.is_file() and p.suffix in (".svg", ".png", ".pdf") and p.name not in keep:
            p.unlink()


def write_tables(out: Path, tables: dict[str, str]) -> None:
    """The paper's tables (:mod:`.paper_tables`) in ``tables/``; older ones no longer made are removed."""
    d = out / TABLES_DIR
    d.mkdir(parents=True, exist_ok=True)
    for name, text in tables.items():
        path, data = d / name, text.encode("utf-8")
        if not path.exists() or path.read_bytes() != data:
            atomic_write_bytes(path, data)
    for p in d.iterdir():
        if p.is_file() and p.suffix in (".csv", ".tex") and p.name not in tables:
            p.unlink()


#: data-* attributes are for the page's scripts and the tests; the PDF keeps only those its CSS reads
_DATA_ATTR = re.compile(r'\sdata-(?!label=|running=)[a-z0-9-]+="[^"]*"')


def render_pdf(html_text: str, base: Path) -> bytes:
    html_text = _DATA_ATTR.sub("", html_text)   # ~7,000 attributes fewer to parse and match: ~1 s
    for name in ("weasyprint", "weasyprint.progress", "fontTools"):  # before the import: it logs too
        logging.getLogger(name).setLevel(logging.ERROR)
    import weasyprint

    # a fixed identifier: otherwise the PDF's /ID would differ between two renders
    return weasyprint.HTML(string=html_text, base_url=str(base) + os.sep).write_pdf(pdf_identifier=b"wmr_exp-report")


def render(sweep, out_dir=None, pdf: bool = True, started: float | None = None) -> dict:
    """Render the report of ``sweep`` (a :class:`.load.Sweep`, or its folder) into ``out_dir``."""
    clock = [("start", time.perf_counter() if started is None else started, time.process_time())]

    def tick(stage):
        clock.append((stage, time.perf_counter(), time.process_time()))

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(Path(sweep))
    root = sweep.root
    tick("load")
    env = environment()
    out = Path(out_dir) if out_dir is not None else root
    out.mkdir(parents=True, exist_ok=True)
    ctx, figs, pending = build_context(sweep)
    tick("tables+figures")
    d = template_dir()
    ctx["css"] = (d / "report.css").read_text(encoding="utf-8")
    ctx["js"] = (d / "report.js").read_text(encoding="utf-8")
    template = env.get_template("report.html.j2")
    html_path, pdf_path = out / REPORT_HTML, out / REPORT_PDF
    result = {"html": html_path, "pdf": None}
    try:
        if pdf:   # while the workers draw the per-scenario figures (the PDF points to report.html for them)
            write_figures(out, figs, prune=False)
            for_pdf = template.render(**ctx, for_pdf=True, src=lambda f: f"{FIGURES_DIR}/{f.print_filename}")
            pdf_bytes = render_pdf(for_pdf, out)
            tick("pdf")
        figs = figs + pending.collect()
    except BaseException:
        pending.cancel()
        raise
    tick("scenario figures")
    text = template.render(**ctx, for_pdf=False, src=lambda f: f.uri)
    atomic_write_bytes(html_path, text.encode("utf-8"))
    write_figures(out, figs)
    write_tables(out, ctx["paper_tables"])
    if pdf:
        atomic_write_bytes(pdf_path, pdf_bytes)
        result["pdf"] = pdf_path
    tick("html")
    result["problems"] = list(sweep.problems)
    # wall and CPU seconds of each stage (returned only: the files stay free of times)
    result["timings"] = {b[0]: {"wall": round(b[1] - a[1], 3), "cpu": round(b[2] - a[2], 3)}
                         for a, b in zip(clock, clock[1:])}
    return result
