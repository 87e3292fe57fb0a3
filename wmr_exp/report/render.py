"""Assemble the report: tables, figures, notes, provenance -> ``report.html`` and ``report.pdf``.

The HTML is one self-contained file (figures inline as data URIs, CSS and a few lines of JS
inline). The PDF is WeasyPrint's rendering of the same page with the print CSS (A4, page
numbers, vector figures); WeasyPrint reads the figures from ``report_figures/`` (the same
bytes) instead of parsing megabytes of base64. Nothing time-dependent goes in: rendering
twice gives the same bytes.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

import jinja2

from . import figures as F
from . import jobs as J
from .content import (controller_configs, family_note, fmt, metric_headers, notes, provenance, scenario_tables,
                      slugify, summary)
from ..experiment.io.run_files import atomic_write_bytes
from ..names import REPORT_HTML, REPORT_PDF
from .load import SeriesError, Sweep, load_sweep, read_series
from .paper_figs import paper_figures, pick_run
from .stats import ALPHA_CVAR, BOX_METRICS, MIN_PAIRS, N_RESAMPLES, REFERENCE, TEST_METRICS, all_scenarios

TEMPLATE_DIR_ENV = "WMR_EXP_REPORT_TEMPLATES"
MAX_FIGURE_SCENARIOS = 12   # per-run figures for at most this many scenarios (the cost stays bounded)
PRINT_PNG_FROM = 4          # from this many scenarios with figures on, the PDF gets their PNG copies
HEATMAP_METRICS = ("iae_pos_post", "chatter_rms", "control_effort")
FIGURES_DIR = "report_figures"
PAPER_SWEEP = "paper"


def scenario_jobs(sweep: Sweep, colors: dict) -> list[J.ScenarioJob]:
    """One figure job per scenario shown (the first MAX_FIGURE_SCENARIOS)."""
    df = sweep.df
    usable = df[df["status"].isin(["ok", "lost", "diverged"])].sort_values(["seed", "run_dir"], kind="stable")
    by = {key: g for key, g in usable.groupby(["scenario", "controller_label"], sort=False)}
    jobs = []
    shown = sweep.scenarios[:MAX_FIGURE_SCENARIOS]
    for i, name in enumerate(shown):
        cands = []
        for c in sweep.controllers:
            g = by.get((name, c))
            if g is not None:
                runs = [(rd, int(s) if s is not None and s == s else 0)
                        for rd, s in zip(g["run_dir"], g["seed"].astype("float64"))]
                cands.append((c, runs))
        jobs.append(J.ScenarioJob(i, name, section_slug(i, name), cands, colors,
                                  print_png=len(shown) >= PRINT_PNG_FROM))
    return jobs


def section_slug(i: int, name: str) -> str:
    return f"s{i + 1}-{slugify(name)}"[:60]


def heatmaps(sweep: Sweep) -> tuple[list, str]:
    if not sweep.scenario_keys or len(sweep.scenarios) < 2:
        return [], "One scenario only: no controller × scenario heatmap."
    if "disturbance" in sweep.scenario_keys:
        key = "disturbance"
        declared = sweep.declared.get("disturbance", [])
        cols = sorted(sweep.df["disturbance"].unique(),
                      key=lambda v: (declared.index(v) if v in declared else len(declared), v))
    else:
        key, cols = "scenario", sweep.scenarios
    return [F.fig_heatmap(sweep.df, sweep.controllers, cols, key, m, f"heatmap-{m}") for m in HEATMAP_METRICS], ""


def paper_section(sweep: Sweep) -> dict:
    """The paper's Figs. 3–8 from the ``paper`` sweep."""
    r = pick_run(sweep.df)
    if r is None:
        return {"figs": [], "note": "No finished run of the paper controller: Figs. 3–8 cannot be regenerated."}
    try:
        s = read_series(sweep.root, r["run_dir"])
    except SeriesError as exc:
        sweep.problem(r["run_dir"], exc.file, exc.reason)
        return {"figs": [], "note": f"Figs. 3–8 cannot be regenerated: {exc.file} is unreadable ({exc.reason})."}
    d = str(r["disturbance"]) if "disturbance" in r.index else ""
    where = (f"Regenerated from run {r['run_dir']} (controller paper" + (f", disturbance {d}" if d else "")
             + f", seed {int(r['seed']) if r['seed'] == r['seed'] else 0}).")
    return {"figs": paper_figures(s, where), "note": where}


def build_context(sweep: Sweep) -> tuple[dict, list]:
    colors = F.colors(sweep.controllers)
    jobs = scenario_jobs(sweep, colors)
    workers = J.Workers(str(sweep.root), jobs)
    try:
        # meanwhile, in this process: statistics, sweep-level figures, text
        scen_stats, family = all_scenarios(sweep)
        configs = controller_configs(sweep)
        with F.style():
            box = F.fig_boxplots(sweep.df, sweep.controllers, BOX_METRICS, colors)
            heat, heat_note = heatmaps(sweep)
            paper = paper_section(sweep) if sweep.name == PAPER_SWEEP else {"figs": [], "note": ""}
        prov = provenance(sweep)
        results = workers.results()
    finally:
        workers.close()
    sections = []
    for i, st in enumerate(scen_stats):
        sec = {"name": st.name, "slug": section_slug(i, st.name), **scenario_tables(st, colors, family),
               "figs": [], "fig_note": ""}
        if i < len(results):
            res = results[i]
            for p in res.problems:
                sweep.problem(p["run_dir"], p["file"], p["reason"])
            sec["figs"] = res.figs
            parts = []
            if res.unreadable:
                parts.append("Series unreadable, left out (see the summary): " + ", ".join(res.unreadable) + ".")
            if res.missing:
                parts.append("No readable series for " + ", ".join(res.missing) + ": not in these figures.")
            sec["fig_note"] = " ".join(parts)
        sections.append(sec)
    ctx = {
        "title": f"wmr_exp report: {sweep.name}",
        "name": sweep.name,
        "summary": summary(sweep),
        "notes": notes(sweep, configs),
        "sections": sections,
        "more_scenarios": max(0, len(sections) - MAX_FIGURE_SCENARIOS),
        "max_fig_scenarios": MAX_FIGURE_SCENARIOS,
        "metrics": metric_headers(),
        "test_metrics": metric_headers(TEST_METRICS),
        "family": family,
        "family_note": family_note(family),
        "n_resamples": N_RESAMPLES,
        "box": box,
        "heatmaps": heat,
        "heat_note": heat_note,
        "paper": paper,
        "is_paper": sweep.name == PAPER_SWEEP,
        "problems": sweep.problems,
        "provenance": prov,
        "reference": REFERENCE,
        "alpha": ALPHA_CVAR,
        "min_pairs": MIN_PAIRS,
        "scenario_keys": sweep.scenario_keys,
    }
    all_figs = [f for s in sections for f in s["figs"]] + ([box] if box else []) + heat + paper["figs"]
    return ctx, all_figs


def template_dir() -> Path:
    env = os.environ.get(TEMPLATE_DIR_ENV)
    return Path(env) if env else Path(__file__).resolve().parents[2] / "report_templates"


def environment() -> jinja2.Environment:
    d = template_dir()
    for name in ("report.html.j2", "report.css", "report.js"):
        if not (d / name).is_file():
            raise FileNotFoundError(f"{d / name}: report template missing (or set {TEMPLATE_DIR_ENV})")
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(d)), autoescape=jinja2.select_autoescape(["j2"]),
                             trim_blocks=True, lstrip_blocks=True, undefined=jinja2.StrictUndefined,
                             keep_trailing_newline=True)
    env.filters["fmt"] = fmt
    return env


def write_figures(out: Path, figs: list) -> None:
    """The figures as files too (SPEC §7); files of earlier renders that are no longer used are removed."""
    d = out / FIGURES_DIR
    d.mkdir(parents=True, exist_ok=True)
    keep = set()
    for f in figs:
        for name, data in ((f.filename, f.data), (f.print_filename, f.print_data)):
            if data is None or name in keep:
                continue
            keep.add(name)
            path = d / name
            if not path.exists() or path.read_bytes() != data:
                atomic_write_bytes(path, data)
    for p in d.iterdir():
        if p.is_file() and p.suffix in (".svg", ".png") and p.name not in keep:
            p.unlink()


def render_pdf(html_text: str, base: Path) -> bytes:
    for name in ("weasyprint", "weasyprint.progress", "fontTools"):  # before the import: it logs too
        logging.getLogger(name).setLevel(logging.ERROR)
    import weasyprint

    # a fixed identifier: otherwise the PDF's /ID would differ between two renders
    return weasyprint.HTML(string=html_text, base_url=str(base) + os.sep).write_pdf(pdf_identifier=b"wmr_exp-report")


def render(sweep_dir, out_dir=None, pdf: bool = True) -> dict:
    clock = [("start", time.perf_counter(), time.process_time())]

    def tick(stage):
        clock.append((stage, time.perf_counter(), time.process_time()))

    root = Path(sweep_dir)
    sweep = load_sweep(root)
    tick("load")
    env = environment()
    out = Path(out_dir) if out_dir is not None else root
    out.mkdir(parents=True, exist_ok=True)
    ctx, figs = build_context(sweep)
    tick("tables+figures")
    d = template_dir()
    ctx["css"] = (d / "report.css").read_text(encoding="utf-8")
    ctx["js"] = (d / "report.js").read_text(encoding="utf-8")
    template = env.get_template("report.html.j2")
    text = template.render(**ctx, src=lambda f: f.uri)
    html_path, pdf_path = out / REPORT_HTML, out / REPORT_PDF
    atomic_write_bytes(html_path, text.encode("utf-8"))
    write_figures(out, figs)
    tick("html")
    result = {"html": html_path, "pdf": None, "problems": list(sweep.problems)}
    if pdf:
        for_pdf = template.render(**ctx, src=lambda f: f"{FIGURES_DIR}/{f.print_filename}")
        atomic_write_bytes(pdf_path, render_pdf(for_pdf, out))
        result["pdf"] = pdf_path
        tick("pdf")
    # wall and CPU seconds of each stage (returned only: the files stay free of times)
    result["timings"] = {b[0]: {"wall": round(b[1] - a[1], 3), "cpu": round(b[2] - a[2], 3)}
                         for a, b in zip(clock, clock[1:])}
    return result
