"""The report's text and tables as plain data for the template (no figures, no I/O but small reads)."""

from __future__ import annotations

import math
import re
from collections import Counter
from fractions import Fraction

import pandas as pd

from ..core.metrics import METRIC_UNITS
from .load import Sweep, finite, one_line, run_config, run_provenance
from .stats import MIN_PAIRS, REFERENCE, SIGNIFICANCE, TABLE_METRICS, ScenarioStats, min_p, pairs_needed

MAX_LISTED = 200  # failed/diverged runs listed by name

METRIC_TITLES = {
    "iae_pos_post": "IAE pos. after T_tr", "peak_err_post": "peak error after T_tr", "onset_peak": "onset peak",
    "recovery_time": "recovery time", "chatter_rms": "chatter RMS", "control_effort": "control effort",
    "switch_rate": "switch rate", "xi_drift": "ξ̂ drift",
    "iae_pos": "IAE pos.", "itae_pos": "ITAE pos.", "conv_time": "conv. time", "reach_time": "reach time",
    "ss_err_pos": "s.s. error", "chattering_tv": "chatter TV", "chattering_hf": "chatter HF",
    "peak_torque": "peak torque",
}
METRIC_HELP = {
    "iae_pos_post": "sum of e_pos dt over W = [T_tr, T), after the start-up transient",
    "peak_err_post": "max e_pos over W", "onset_peak": "max e_pos within the onset window after the "
    "disturbance onset, minus e_pos at the onset (n/a: no onset)",
    "recovery_time": "first t - t_on from which e_pos stays within tol_pos to the end (n/a: no onset)",
    "chatter_rms": "RMS over W of the torque above the cut-off (zero-phase Butterworth high-pass, order 4)",
    "control_effort": "sum ||tau||^2 dt over the run", "switch_rate": "sign changes of tau_(k+1) - tau_k per "
    "second over W, mean of the wheels", "xi_drift": "||xi_hat(T) - xi_hat(T/2)|| / (T/2)",
    "iae_pos": "sum |e_pos| dt", "itae_pos": "sum t |e_pos| dt",
    "conv_time": "first t from which e_pos and |theta_e| stay within tolerance to the end",
    "reach_time": "first t from which ||s|| stays within tolerance to the end",
    "ss_err_pos": "RMS of e_pos over the last 20 %",
    "chattering_tv": "torque total variation per second over the second half",
    "chattering_hf": "share of the torque power above 50 Hz over the second half",
    "peak_torque": "max |tau_i|",
}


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
        if not finite(cell.half):
            ci = f"n = {cell.n}"
        elif cell.half <= 1e-9 * abs(cell.mean):  # the same on every seed up to rounding
            ci = "± 0"
        else:
            ci = f"± {fmt(cell.half, 2)}"
    return {"main": main, "ci": ci, "best": cell.best, "mean": attr(cell.mean), "lo": attr(cell.lo),
            "hi": attr(cell.hi), "half": attr(cell.half), "n": cell.n}


def _test_cell(t) -> dict:
    if t.n == 0:
        text, sub = "no finite pairs", ""
    elif t.n < MIN_PAIRS:
        text, sub = f"too few seeds (n = {t.n})", ""
    else:
        text = f"p = {fmt(t.p, 3)}"
        sub = f"r = {t.r:+.2f}" if finite(t.r) else ""
    delta = ""
    if finite(t.median_diff):
        delta = f"Δ̃ {fmt(t.median_diff, 3)}"
        if finite(t.rel_diff):
            pct = 100 * t.rel_diff
            delta += f" ({pct:+.0f} %)" if abs(pct) >= 10 else f" ({pct:+.2g} %)"
    return {"text": text, "sub": sub, "p": attr(t.p), "r": attr(t.r), "n": t.n, "delta": delta,
            "note": t.note, "significant": finite(t.p) and t.p < SIGNIFICANCE}


def test_note(st: ScenarioStats) -> str:
    n = st.max_pairs
    if REFERENCE not in st.controllers:
        return f"No {REFERENCE} controller in this scenario: no paired tests."
    if len(st.controllers) == 1:
        return f"Only {REFERENCE} in this scenario: nothing to compare."
    if n < MIN_PAIRS:
        return (f"Too few seeds for a test: at most {n} paired seed(s) per controller. The signed-rank test is not "
                f"run below {MIN_PAIRS} pairs, and p < {SIGNIFICANCE:g} needs at least {pairs_needed()} pairs "
                f"that differ.")
    if min_p(n) > SIGNIFICANCE:
        return (f"Too few seeds for a significant result: with {n} paired seeds the smallest two-sided p a "
                f"signed-rank test can give is {min_p(n):.3g} > {SIGNIFICANCE:g} (at least {pairs_needed()} pairs "
                f"are needed), so these p-values cannot show a difference; they are listed for completeness.")
    return f"{n} paired seeds; p < {SIGNIFICANCE:g} in bold."


def scenario_tables(st: ScenarioStats, colors: dict) -> dict:
    rows = []
    for c in st.controllers:
        cells = [{"metric": m, **_cell(st.table[c][m])} for m in TABLE_METRICS]
        worst = [{"metric": m, "text": fmt(st.worst[c][m]), "value": attr(st.worst[c][m]),
                  "best": c in st.worst_best[m]} for m in TABLE_METRICS]
        rows.append({"controller": c, "color": hex_color(colors[c]), "counts": st.counts[c], "cells": cells,
                     "worst": worst})
    tests = [{"controller": c, "cells": [{"metric": m, **_test_cell(by_metric[m])} for m in TABLE_METRICS]}
             for c, by_metric in st.tests.items()]
    return {"rows": rows, "tests": tests, "test_note": test_note(st), "has_tests": bool(tests)}


def metric_headers() -> list[dict]:
    return [{"key": m, "title": METRIC_TITLES[m], "unit": METRIC_UNITS.get(m, ""), "help": METRIC_HELP[m]}
            for m in TABLE_METRICS]


# --------------------------------------------------------------------------- provenance
def provenance(sweep: Sweep) -> dict:
    keys: dict[str, Counter] = {}
    unreadable = 0
    for rd in sweep.df["run_dir"]:
        p = run_provenance(sweep.root, rd)
        if p is None:
            unreadable += 1
            if (sweep.root / rd / "provenance.json").exists():
                sweep.problem(rd, f"{rd}/provenance.json", "unreadable (not a JSON object)")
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
