"""The report's text and tables as plain data for the template (no figures, no I/O but small reads)."""

from __future__ import annotations

import math
import re
from collections import Counter
from fractions import Fraction

import pandas as pd

from ..core.metrics import METRIC_UNITS, METRICS
from ..names import PROVENANCE
from .load import Sweep, finite, one_line, read_provenance, run_config
from .stats import (MIN_PAIRS, SIGNIFICANCE, TABLE_METRICS, TEST_METRICS, Family, ScenarioStats, min_p,
                    pairs_needed)

MAX_LISTED = 200  # failed/diverged runs listed by name

METRIC_TITLES = {m.name: m.title for m in METRICS.values()}  # the metric registry's (wmr_exp.core.metrics)
METRIC_HELP = {m.name: m.help for m in METRICS.values()}


# --------------------------------------------------------------------------- formatting
def fmt(x, digits: int = 4) -> str:
    """A number for reading: 4 significant digits, ∞, n/a."""
    if x is None:
        return "–"
    try:
        x = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "∞" if x > 0 else "−∞"
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def attr(x) -> str:
    """A number as a data attribute: full precision (repr), 'inf', '-inf', 'nan'."""
    try:
        x = float(x)
    except (TypeError, ValueError):
        return ""
    if math.isnan(x):
        return "nan"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    return repr(x)


def slugify(text: str) -> str:
    s = re.sub(r"[^A-Za-z0-9]+", "-", str(text)).strip("-").lower()
    return s or "x"


def frac(x: float) -> str:
    """4/3 for 1.3333333333333333, but 1.5 for 1.5."""
    if len(repr(float(x))) <= 8:
        return fmt(x)
    f = Fraction(x).limit_denominator(12)
    return f"{f.numerator}/{f.denominator}" if abs(float(f) - x) < 1e-12 else fmt(x)


def hex_color(rgb) -> str:
    return "#%02x%02x%02x" % tuple(int(round(255 * v)) for v in rgb[:3])


# --------------------------------------------------------------------------- summary
def summary(sweep: Sweep) -> dict:
    df = sweep.df
    counts = Counter(df["status"])
    swept = []
    for k in [k for k in sweep.override_keys if k not in sweep.fixed and not k.startswith(("sweep", "hydra"))]:
        if k == "seed":
            vals = [str(s) for s in sweep.seeds]
        else:
            declared = sweep.declared.get(k, [])
            vals = sorted(df[k].unique(), key=lambda v: (declared.index(v) if v in declared else len(declared), v))
        swept.append({"key": k, "values": list(vals), "n": len(vals)})
    bad = df[df["status"] != "ok"].sort_values(["status", "run_dir"], kind="stable")
    rows = []
    for _, r in bad.head(MAX_LISTED).iterrows():
        t = r.get("t_diverge", math.nan)
        if r["status"] == "diverged":
            reason = (f"diverged at t = {fmt(t)} s: the state left the divergence limit" if finite(t)
                      else "diverged")
        elif r["status"] == "lost":
            reason = (f"lost from t = {fmt(t)} s: e_pos stayed above metrics.lost_pos to the end" if finite(t)
                      else "lost")
        else:
            reason = one_line(r.get("error", "") or "") or "no message recorded"
        rows.append({"run_dir": r["run_dir"], "controller": r["controller_label"], "scenario": r["scenario"],
                     "seed": "" if pd.isna(r["seed"]) else int(r["seed"]), "status": r["status"], "reason": reason})
    return {"n_runs": len(df), "ok": counts.get("ok", 0), "lost": counts.get("lost", 0),
            "diverged": counts.get("diverged", 0),
            "failed": counts.get("failed", 0), "swept": swept, "fixed": sweep.fixed, "bad": rows,
            "bad_more": max(0, len(bad) - MAX_LISTED), "n_controllers": len(sweep.controllers),
            "n_scenarios": len(sweep.scenarios), "n_seeds": len(sweep.seeds)}


def controller_configs(sweep: Sweep) -> dict[str, dict]:
    """One resolved config per controller (its first run with a readable config)."""
    out = {}
    df = sweep.df
    for c in sweep.controllers:
        dirs = list(df.loc[df["controller_label"] == c, "run_dir"])
        for rd in dirs[:3]:
            cfg = run_config(sweep.root, rd)
            if cfg:
                out[c] = cfg
                break
        else:
            sweep.problem(dirs[0], f"{dirs[0]}/config.yaml", "missing or unreadable (and .hydra/config.yaml)")
    return out


# --------------------------------------------------------------------------- per scenario
def _cell(cell) -> dict:
    if cell.n == 0:
        main, ci = "–", ""
    elif cell.n_inf:
        main = "never" if cell.n_inf == cell.n else "∞"
        ci = "" if cell.n_inf == cell.n else f"{cell.n_inf}/{cell.n} never"
    else:
        main = fmt(cell.mean)
        if cell.single:
            ci = "n = 1 (one run)"
        elif not (finite(cell.lo) and finite(cell.hi)):
            ci = f"n = {cell.n}"
        else:
            ci = f"[{fmt(cell.lo, 3)}, {fmt(cell.hi, 3)}]"
    if cell.best:   # a star names the runs behind it
        tag = "one run" if cell.single else f"n = {cell.n}"
        if tag not in ci:
            ci = f"{ci} · {tag}" if ci else tag
    return {"main": main, "ci": ci, "best": cell.best, "mean": attr(cell.mean), "lo": attr(cell.lo),
            "hi": attr(cell.hi), "n": cell.n, "single": int(cell.single)}


def _test_cell(t, unit: str) -> dict:
    if t.n == 0:
        text, sub = ("all tied at ∞" if t.n_tied else "no pairs"), ""
    elif t.n < MIN_PAIRS:
        text, sub = f"too few seeds (n = {t.n})", ""
    else:
        text = f"p = {fmt(t.p, 3)}"
        sub = f"p_Holm = {fmt(t.p_holm, 3)}" if finite(t.p_holm) else ""
        if finite(t.r):
            sub += f", r = {t.r:+.2f}"
    delta = ""
    if t.median_diff == t.median_diff:  # not NaN
        delta = f"Δ̃ {fmt(t.median_diff, 3)} {unit}".rstrip()
        if finite(t.lo):
            delta += f" [{fmt(t.lo, 3)}, {fmt(t.hi, 3)}]"
        if finite(t.rel_diff):
            pct = 100 * t.rel_diff
            delta += f" ({pct:+.0f} %)" if abs(pct) >= 10 else f" ({pct:+.2g} %)"
    note = t.note
    if t.n_worst:
        note = (note + "; " if note else "") + f"{t.n_worst} pair(s) with one side diverged (counted as worst)"
    if t.n_tied and t.n:
        note = (note + "; " if note else "") + f"{t.n_tied} pair(s) both ∞, dropped as ties"
    return {"text": text, "sub": sub, "p": attr(t.p), "p_holm": attr(t.p_holm), "r": attr(t.r), "n": t.n,
            "delta": delta, "median_diff": attr(t.median_diff), "diff_lo": attr(t.lo), "diff_hi": attr(t.hi),
            "note": note, "significant": t.significant}


def test_note(st: ScenarioStats, family: Family) -> str:
    n = st.max_pairs
    ref = st.reference
    if ref not in st.controllers:
        return f"No {ref} controller (the reference) in this scenario: no paired tests."
    if len(st.controllers) == 1:
        return f"Only {ref} in this scenario: nothing to compare."
    if not st.stochastic:
        return ("Deterministic scenario: every seed gives the same run, so each controller is shown once "
                "(n = 1) and nothing is tested.")
    if ref in st.copies:
        return (f"{ref}'s runs are the same on every seed here (one run): no paired tests on copies.")
    copies = [c for c in st.copies if c != ref]
    extra = (f" {', '.join(copies)}: the same run on every seed (n = 1), not tested." if copies else "")
    if n < MIN_PAIRS:
        return (f"Too few seeds for a test: at most {n} paired seed(s) per controller. The signed-rank test is not "
                f"run below {MIN_PAIRS} pairs, and p < {SIGNIFICANCE:g} needs at least {pairs_needed()} pairs "
                f"that differ.{extra}")
    if min_p(n) * max(family.size, 1) >= SIGNIFICANCE:
        return (f"Too few seeds for a significant result: with {n} paired seeds the smallest two-sided p a "
                f"signed-rank test can give is {min_p(n):.3g}, and Holm's correction over the report's "
                f"{family.size} tests needs p < {SIGNIFICANCE / max(family.size, 1):.3g} for the first of them "
                f"(at least {pairs_needed(SIGNIFICANCE, max(family.size, 1))} pairs), so none of these can be "
                f"significant; they are listed for completeness.{extra}")
    return (f"{n} paired seeds; significant after Holm's correction over the report's {family.size} tests "
            f"(p_Holm < {SIGNIFICANCE:g}) in bold.{extra}")


def scenario_tables(st: ScenarioStats, colors: dict, family: Family) -> dict:
    rows = []
    for c in st.controllers:
        cells = [{"metric": m, **_cell(st.table[c][m])} for m in TABLE_METRICS]
        worst = [{"metric": m, "text": fmt(st.worst[c][m]), "value": attr(st.worst[c][m]),
                  "best": c in st.worst_best[m]} for m in TABLE_METRICS]
        rows.append({"controller": c, "color": hex_color(colors[c]), "counts": st.counts[c], "cells": cells,
                     "worst": worst})
    tests = [{"controller": c, "cells": [{"metric": m, **_test_cell(by_metric[m], METRIC_UNITS.get(m, ""))}
                                         for m in TEST_METRICS]}
             for c, by_metric in st.tests.items()]
    drawn = ", ".join(f"{k} {fmt(lo, 3)}…{fmt(hi, 3)}" for k, (lo, hi) in st.drawn.items())
    return {"rows": rows, "tests": tests, "test_note": test_note(st, family), "has_tests": bool(tests),
            "stochastic": st.stochastic, "drawn": drawn, "star_min": st.star_min}


def family_note(family: Family) -> str:
    """One sentence on the report's family of tests."""
    if not family.size:
        return "No paired test in this report (no stochastic scenario with the reference and another controller)."
    sig = (f"{family.significant} of them reach p_Holm < {SIGNIFICANCE:g} (smallest p_Holm = "
           f"{fmt(family.best_holm, 3)})" if family.significant else
           f"none of them reaches p_Holm < {SIGNIFICANCE:g}: the smallest raw p is {fmt(family.best_p, 3)}, "
           f"its Holm-adjusted value {fmt(family.best_holm, 3)}")
    return (f"Family of tests: {family.size} paired Wilcoxon tests in this report (every stochastic scenario × "
            f"controller × tested metric: {', '.join(TEST_METRICS)}), corrected together by Holm's method; "
            f"{sig}.")


def metric_headers(metrics=TABLE_METRICS) -> list[dict]:
    return [{"key": m, "title": METRIC_TITLES[m], "unit": METRIC_UNITS.get(m, ""), "help": METRIC_HELP[m]}
            for m in metrics]


# --------------------------------------------------------------------------- provenance
def provenance(sweep: Sweep) -> dict:
    keys: dict[str, Counter] = {}
    unreadable = 0
    for rd in sweep.df["run_dir"]:
        p, why = read_provenance(sweep.root, rd)
        if p is None:
            unreadable += 1
            if why:
                sweep.problem(rd, f"{rd}/{PROVENANCE}", f"unreadable: {why}")
            continue
        for k, v in p.items():
            if k in ("run_id", "overrides", "seed"):
                continue
            keys.setdefault(k, Counter())[str(v)] += 1
    order = ["git_commit", "git_dirty", "code_hash", "command", "host", "python", "platform"]
    rows = []
    for k in order + sorted(k for k in keys if k not in order):
        if k in keys:
            vals = sorted(keys[k].items(), key=lambda kv: (-kv[1], kv[0]))
            rows.append({"key": k, "values": [{"value": v, "count": n} for v, n in vals]})
    return {"rows": rows, "unreadable": unreadable, "seeds": sweep.seeds, "root": str(sweep.root.resolve()),
            "n": len(sweep.df)}
