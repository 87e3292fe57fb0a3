"""The report's sections other than the statistics: which run each scenario's figures show (and the
figure jobs), the paper's Figs. 3-8, the numeric axes' break points, the optional sections' numbering,
page 1's and the body's sweep-level figures, and the per-scenario figures still being drawn."""

from __future__ import annotations

from . import figures as F
from . import jobs as J
from . import analysis as A
from . import lead as LD
from . import overview_figs as O
from . import rank_figs as RF
from ..core.status import FINISHED
from ..experiment.tune.preset import TUNED_SUFFIX
from .content import fmt, slugify
from .evidence import FAILED, Evidence
from .findings import axis_breaks, axis_finding, cell_text, numeric_axes
from .load import SeriesError, Sweep, read_series
from .paper_figs import figure_notes, paper_figures, pick_run
from .scenario_figs import Look

MAX_FIGURE_SCENARIOS = 12   # per-run figures for at most this many scenarios (the cost stays bounded)
AXIS_METRIC = "peak_err_post"
LEAD_WIDTH = 4.4            # inches: page 1's two figures (narrow, so their text reads at half the page)


class Numbers:
    """Table and figure numbers, handed out in the order the page shows them."""

    def __init__(self):
        self.count = {"Table": 0, "Figure": 0}

    def __call__(self, kind: str) -> str:
        self.count[kind] += 1
        return f"{kind} {self.count[kind]}"


def _candidates(g, first) -> list[tuple]:
    rows = [(rd, int(s) if s is not None and s == s else 0, st, float(t))
            for rd, s, st, t in zip(g["run_dir"], g["seed"].astype("float64"), g["status"], g["t_fail"])]
    return sorted(rows, key=lambda r: r[1] != first)  # the chosen seed first, then by seed (stable)


def shown_seed(g) -> int | None:
    """The seed to draw a scenario with: among the seeds every controller has, the one with the most
    runs that diverged or were lost (the lowest such seed), so a failure is shown, not hidden."""
    sets = [set(h["seed"].dropna().astype(int)) for _, h in g.groupby("controller_label")]
    common = sorted(set.intersection(*sets)) if sets else []
    if not common:
        return None
    bad = g[g["status"].isin(FAILED)].groupby("seed").size()
    return max(common, key=lambda s: (int(bad.get(s, 0)), -s))


def scenario_jobs(sweep: Sweep, look: Look, t_transient: float) -> list[J.ScenarioJob]:
    """One figure job per scenario shown (the first MAX_FIGURE_SCENARIOS): one run per controller,
    the same seed for all (:func:`shown_seed`)."""
    df = sweep.df
    usable = df[df["status"].isin(FINISHED)].sort_values(["seed", "run_dir"], kind="stable")
    by_scen = {s: g for s, g in usable.groupby("scenario", sort=False)}
    jobs = []
    shown = sweep.scenarios[:MAX_FIGURE_SCENARIOS]
    for i, name in enumerate(shown):
        g = by_scen.get(name, usable.iloc[:0])
        first = shown_seed(g)
        by = {c: h for c, h in g.groupby("controller_label", sort=False)}
        cands = [(c, _candidates(by[c], first)) for c in sweep.controllers if c in by]
        n_bad = int((g["status"].isin(FAILED) & (g["seed"] == first)).sum()) if first is not None else 0
        why = (f"Figures: seed {first}, of the seeds every controller ran, the one with the most runs that diverged or "
               f"were lost ({n_bad})." if n_bad else
               f"Figures: seed {first} (no run of this seed diverged or was lost)." if first is not None else "")
        jobs.append(J.ScenarioJob(i, name, section_slug(i, name), cands, look, t_transient, why))
    return jobs


def section_slug(i: int, name: str) -> str:
    return f"s{i + 1}-{slugify(name)}"[:60]


def paired_tests(scen_stats) -> list[dict]:
    """Every paired test of the report, flat (for the significance finding)."""
    out = []
    for st in scen_stats:
        for c, by_metric in st.tests.items():
            for m, t in by_metric.items():
                if t.p_holm == t.p_holm:  # a test was run
                    out.append({"scenario": st.name, "controller": c, "reference": st.reference, "metric": m,
                                "n": t.n, "n_worst": t.n_worst, "diff": t.median_diff, "lo": t.lo, "hi": t.hi,
                                "p": t.p, "p_holm": t.p_holm})
    return out


def paper_section(sweep: Sweep, ev: Evidence, claims: dict) -> dict:
    """The paper's Figs. 3–8 from the ``paper`` sweep, each with what this run shows against the paper."""
    r = pick_run(sweep.df)
    if r is None:
        return {"figs": [], "note": "No finished run of the paper controller: Figs. 3–8 cannot be regenerated."}
    try:
        s = read_series(sweep.root, r["run_dir"])
    except SeriesError as exc:
        sweep.problem(r["run_dir"], exc.file, exc.reason)
        return {"figs": [], "note": f"Figs. 3–8 cannot be regenerated: {exc.file} is unreadable ({exc.reason})."}
    from .run_facts import run_facts
    from .scenario_figs import Run

    facts = run_facts(Run("paper", 0, s, str(r["status"]), float(r["t_fail"])), ev.t_transient)
    d = str(r["disturbance"]) if "disturbance" in r.index else ""
    where = (f"Regenerated from run {r['run_dir']} (controller paper" + (f", disturbance {d}" if d else "")
             + f", seed {int(r['seed']) if r['seed'] == r['seed'] else 0}).")
    fnotes = figure_notes(r, facts, claims, ev.horizon.get(r["scenario"], float("nan")))
    figs = paper_figures(s, where, str(r["status"]), fnotes)
    note = where
    if not any(f.key == "paper-fig7" for f in figs):
        note += " Fig. 7 is not drawn: this run has no disturbance (d ≡ 0)."
    return {"figs": figs, "note": note}


def _axis_section(ev: Evidence, number: Numbers, colors: dict, dash: dict) -> list[dict]:
    out = []
    for key in numeric_axes(ev):
        ax = axis_breaks(ev, key)
        finding = axis_finding(ev, ax)
        table = {"number": "", "axis": ax.name, "key": key, "controllers": ev.sweep.controllers,
                 "levels": [fmt(v) for v in ax.levels],
                 "rows": [{"group": g or key, "cells": [cell_text(ax.cells.get((c, g))) for c in ev.sweep.controllers]}
                          for g in ax.groups]}
        figs = []
        with F.style():
            for k in range(0, len(ax.groups), O.AXIS_PANELS):
                part = ax.groups[k:k + O.AXIS_PANELS]
                fig = O.fig_axis(ax, ev.df, ev.sweep.controllers, colors, dash, AXIS_METRIC,
                                 f"axis-{slugify(key)}" + (f"-{k // O.AXIS_PANELS + 1}" if k else ""), part)
                if fig is not None:
                    figs.append(fig)
        for fig in figs:
            fig.caption = (f"{AXIS_METRIC} (median over the runs that kept tracking) against {ax.name}, one panel per "
                           f"combination of the other scenario keys; × on the top edge: the controller breaks there "
                           f"(at least half of its runs diverged or were lost). What to see: where each curve stops "
                           f"and how the error grows before it does."
                           + (f" Groups {k + 1}–{k + len(part)} of {len(ax.groups)}." if len(figs) > 1 else ""))
        out.append({"finding": finding, "table": table, "figs": figs})
    return out


def number_optional(tuning: dict | None, factorial: dict | None, number: Numbers) -> list:
    """Table and figure numbers of the tuning and factorial sections, in their templates' order;
    their figures."""
    figs = []
    if tuning:
        tuning["numbers"] = {"held_out": number("Table"), "gains": [number("Table") for _ in tuning["studies"]]}
        for f in tuning["figs"]:
            f.number = number("Figure")
        figs += tuning["figs"]
    if factorial:
        for t in factorial["tables"]:
            t["number"] = number("Table")
        for f in factorial["figs"]:
            f.number = number("Figure")
        figs += factorial["figs"]
    return figs


def tuned_sources(tuning: dict | None, configs: dict[str, dict]) -> dict:
    """controller label -> {(loop, key): source} for the gains of tuned presets (their tuning record)."""
    if not tuning:
        return {}
    out = {}
    for study in tuning.get("records", []):
        name = f"{study['controller']}{TUNED_SUFFIX}"
        for label, cfg in configs.items():
            if (cfg.get("controller") or {}).get("name") != name:
                continue
            done = study["budget"]["completed"]
            for key, sp in study["space"].items():
                parts = key.split(".")
                if len(parts) == 3 and parts[0] == "controller":
                    out.setdefault(label, {})[(parts[1], parts[2])] = (
                        f"tuned: best of {done} trials in [{sp['low']:g}, {sp['high']:g}], tuning section")
    return out


def lead_figures(a, sweep: Sweep, colors: dict, dash: dict) -> dict[str, list]:
    """Page 1's figure (the primary metric's CD diagram and the pooled Kaplan–Meier curves), the ranking
    section's (every metric's CD diagram, the performance profiles) and the survival section's."""
    m = LD.primary(a)
    out = {"lead": [], "ranking": [], "survival": []}
    cd1 = RF.fig_cd(a.rankings, [m], colors, "lead-cd", ncols=1, width=LEAD_WIDTH)
    km1 = RF.fig_km(a.survival.curves, sweep.scenarios, sweep.controllers, colors, dash, "lead-km", ncols=1,
                    width=LEAD_WIDTH, pooled=a.survival.pooled_curves)
    if cd1 is not None:
        cd1.caption = (f"Average rank on {m} over the scenario × seed blocks (1 = lowest); a bar joins controllers "
                       f"that do not differ (Nemenyi, 0.05). Every metric: section 4.")
        out["lead"].append(cd1)
    if km1 is not None:
        km1.caption = ("Kaplan–Meier: the share of runs still tracking (divergence or loss = event, horizon = "
                       "censored), all scenarios together; per scenario: section 5.")
        out["lead"].append(km1)
    cd = RF.fig_cd(a.rankings, list(A.RANK_METRICS), colors, "cd")
    if cd is not None:
        cd.caption = ("Critical-difference diagrams (Demšar 2006), one per headline metric: average ranks over the "
                      "scenario × seed blocks, Friedman's test, Nemenyi's CD at 0.05; a bar joins controllers that do "
                      "not differ.")
        out["ranking"].append(cd)
    pp = RF.fig_profiles(a.profiles, A.PROFILE_TAUS, list(A.RANK_METRICS), sweep.controllers, colors, dash, "profiles")
    if pp is not None:
        pp.caption = ("Performance profiles (Dolan & Moré 2002; Agarwal et al. 2021): the share of scenario × seed "
                      "blocks in which a controller's metric is within τ times the block's best; a run that diverged "
                      "never is. What to see: high on the left is often best, high on the right rarely far off.")
        out["ranking"].append(pp)
    km = RF.fig_km(a.survival.curves, sweep.scenarios, sweep.controllers, colors, dash, "km")
    if km is not None:
        km.caption = ("Kaplan–Meier curves per scenario: the share of runs still tracking against time (events: "
                      "divergence, onset of a loss; censored at the horizon). Table of medians and log-rank tests "
                      "above.")
        out["survival"].append(km)
    return out


class Pending:
    """The per-scenario figures still being drawn by the workers (phase 1): :meth:`collect` waits for them,
    numbers them (they are the page's last figures) and puts them in their sections."""

    def __init__(self, workers, jobs, sections, number, sweep):
        self.workers, self.jobs, self.sections, self.number, self.sweep = workers, jobs, sections, number, sweep

    def collect(self) -> list:
        try:
            results = self.workers.results(1)
        finally:
            self.workers.close()
        figs = []
        for i, res in enumerate(results):
            sec = self.sections[i]
            for p in res.problems:
                self.sweep.problem(p["run_dir"], p["file"], p["reason"])
            for f in res.figs:
                f.number = self.number("Figure")
            sec["figs"] = res.figs
            parts = [self.jobs[i].why] if self.jobs[i].why else []
            if res.unreadable:
                parts.append("Series unreadable, left out (see the summary): " + ", ".join(res.unreadable) + ".")
            if res.missing:
                parts.append("No readable series for " + ", ".join(res.missing) + ": not in these figures.")
            sec["fig_note"] = " ".join(parts)
            figs += res.figs
        return figs

    def cancel(self) -> None:
        self.workers.close()
