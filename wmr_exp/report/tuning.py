"""The report's tuning section, when the sweep ran tuned presets (``<sweep>/tuning/``).

It states the protocol (from the studies' records), shows each controller's default and tuned
gains side by side with the declared search ranges, scores default and tuned on *this*
sweep's runs (held-out seeds) with the study's own objective, and draws each controller's
Pareto fronts from its trials: tracking (``iae_pos_post``) against control effort and against
chattering (``chatter_rms``).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..experiment.tune.objective import run_objective
from ..experiment.tune.preset import HISTORY, RECORD
from ..experiment.tune.protocol import Objective
from ..names import TUNING_DIR
from ..untrusted import Unsafe, check_rel, load_json_bounded, read_inside, read_parquet_bounded
from . import figures as F

TRACKING, EFFORT, CHATTER = "iae_pos_post", "control_effort", "chatter_rms"
MAX_RECORD, MAX_TRIALS = 16 * 2**20, 1_000_000
MIN_TEST_PAIRS = 6  # a two-sided signed-rank test cannot reach p < 0.05 with fewer


def load_records(root: Path) -> list[dict]:
    """The tuning records in ``root/tuning`` (each with its trial history as ``trials``)."""
    d = Path(root) / TUNING_DIR
    out = []
    for path in sorted(d.glob(f"*{RECORD}")) if d.is_dir() and not d.is_symlink() else []:
        try:  # untrusted: bounded, a regular file inside the folder, a plain controller name
            rec = load_json_bounded(read_inside(d, path.name, MAX_RECORD), path.name)
            name = check_rel(str(rec["controller"])) if isinstance(rec, dict) else ""
            hist = f"{name}{HISTORY}"
            rec["trials"] = (read_parquet_bounded(hist, hist, root=d, max_rows=MAX_TRIALS, pandas=True)
                             if "/" not in name and os.path.lexists(d / hist) else pd.DataFrame())
        except (Unsafe, KeyError, TypeError, ValueError):
            continue  # not a record this report can read: the tuning section leaves it out
        out.append(rec)
    return out


def front(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated points (both minimised), sorted by x."""
    ok = np.flatnonzero(np.isfinite(x) & np.isfinite(y))
    order = ok[np.lexsort((y[ok], x[ok]))]
    keep, best = [], math.inf
    for i in order:
        if y[i] < best:
            keep.append(i)
            best = y[i]
    return np.array(keep, dtype=int)


def protocol(records: list[dict]) -> dict:
    """The protocol the studies share (and whether they all do)."""
    first = records[0]
    keys = ("budget", "sampler", "objective", "train", "fixed")
    shared = {k: first[k] for k in keys if k != "fixed"}
    same = all(all(r[k] == first[k] for k in keys if k != "fixed") for r in records[1:])
    obj = first["objective"]
    terms = " + ".join(f"{w:g} · {m}" for m, w in obj["terms"].items())
    return {**shared, "same": same, "formula": terms, "penalty": obj["penalty"],
            "scenarios": [(n, " ".join(o)) for n, o in first["train"]["scenarios"].items()],
            "code": sorted({r["code"].get("git_commit", "?")[:12] + (" (dirty)" if r["code"].get("git_dirty") == "true" else "")
                            for r in records}),
            "tools": f"optuna {first['code'].get('optuna')} (ask and tell, hydra/sweeper=wmr_exp_tune)"}


def gains_table(rec: dict) -> list[dict]:
    rows = []
    for key, sp in rec["space"].items():
        rows.append({"key": key.removeprefix("controller."), "unit": sp.get("unit", ""),
                     "range": f"[{sp['low']:g}, {sp['high']:g}] {sp['scale']}",
                     "default": rec["default"]["params"].get(key), "tuned": rec["best"]["params"].get(key)})
    for key, value in (rec.get("fixed") or {}).items():
        rows.append({"key": key.removeprefix("controller."), "unit": "", "range": "fixed (not tuned)",
                     "default": value, "tuned": value})
    return rows


def held_out(df: pd.DataFrame, rec: dict) -> dict:
    """Default vs tuned on this sweep's runs, scored with the study's objective, paired by
    scenario and seed (identical pairs of a deterministic scenario counted once)."""
    from scipy import stats

    name = rec["controller"]
    obj = Objective(rec["objective"]["terms"], rec["objective"]["penalty"])
    col = "controller" if "controller" in df else "controller_name"
    score = lambda g: {(r.scenario, int(r.seed) if r.seed == r.seed else 0): run_objective(r._asdict(), obj)
                       for r in g.itertuples(index=False)}
    d = score(df[df[col] == name])
    t = score(df[df[col] == f"tuned/{name}"])
    keys = sorted(set(d) & set(t))
    seeds = sorted({k[1] for k in keys})
    pairs = {}
    for k in keys:
        pairs.setdefault((k[0], d[k], t[k]), k)  # a deterministic scenario's copies: one pair
    jd = np.array([p[1] for p in pairs])
    jt = np.array([p[2] for p in pairs])
    out = {"controller": name, "n": len(jd), "seeds": seeds, "default": float(np.mean(jd)) if len(jd) else math.nan,
           "tuned": float(np.mean(jt)) if len(jt) else math.nan,
           "median_diff": float(np.median(jt - jd)) if len(jd) else math.nan,
           "better": int(np.sum(jt < jd)), "worse": int(np.sum(jt > jd)), "p": math.nan,
           "train_default": rec["default"]["objective"], "train_tuned": rec["best"]["objective"]}
    diff = jt - jd
    if np.count_nonzero(diff) >= MIN_TEST_PAIRS:
        out["p"] = float(stats.wilcoxon(jt, jd).pvalue)
    return out


def pareto_figure(records: list[dict], x_metric: str, key: str, colors: dict) -> F.Fig:
    fig = F.new_figure(F.HALF_WIDTH, 3.2)
    ax = fig.add_subplot()
    units = F.metric_units()
    for rec in records:
        name, tr = rec["controller"], rec["trials"]
        if tr.empty or x_metric not in tr or TRACKING not in tr:
            continue
        c = colors.get(name, "k")
        x, y = tr[x_metric].to_numpy(float), tr[TRACKING].to_numpy(float)
        clean = (tr["n_ok"] == tr["n_runs"]).to_numpy() if "n_ok" in tr else np.ones(len(tr), bool)
        ax.scatter(x[clean], y[clean], s=6, color=c, alpha=0.3, linewidths=0)
        ax.scatter(x[~clean], y[~clean], s=8, color=c, alpha=0.5, marker="x", linewidths=0.6)
        x, y = np.where(clean, x, np.nan), np.where(clean, y, np.nan)
        idx = front(x, y)
        if len(idx):
            ax.step(x[idx], y[idx], where="post", color=c, lw=1.2, label=name)
        dx, dy = rec["default"].get(x_metric), rec["default"].get(TRACKING)
        bx, by = rec["best"].get(x_metric), rec["best"].get(TRACKING)
        if dx is not None and dy is not None:
            ax.scatter([dx], [dy], marker="s", s=28, facecolors="none", edgecolors=c, linewidths=1.2)
        if bx is not None and by is not None:
            ax.scatter([bx], [by], marker="*", s=60, color=c, edgecolors="k", linewidths=0.4)
    pts = np.concatenate([np.asarray(c.get_offsets(), dtype=float).reshape(-1, 2) for c in ax.collections]
                         or [np.zeros((0, 2))])
    pts = pts[np.isfinite(pts).all(axis=1)]  # matplotlib draws only points finite in both
    if len(pts) == 0:
        ax.text(0.5, 0.5, "no trial with a finite point", transform=ax.transAxes, ha="center", va="center")
    else:
        if (pts[:, 0] > 0).all():
            ax.set_xscale("log")
        if (pts[:, 1] > 0).all():
            ax.set_yscale("log")
    ax.set_xlabel(f"{x_metric} ({units.get(x_metric, '')}), mean over the training runs")
    ax.set_ylabel(f"{TRACKING} ({units.get(TRACKING, '')})")
    F.top_legend(fig, ax)
    what = "control effort" if x_metric == EFFORT else "chattering"
    return F.finish(fig, key, f"Pareto fronts: tracking against {what}",
                    "Every trial of each study (dots: the means over its training runs; ×: a trial with a "
                    "diverged, lost or failed run, its means over the ok runs, left out of the front), the "
                    "non-dominated front of each controller (line), its default gains (square) and the tuned "
                    "gains (star, the best objective, which weighs both axes). Log axes where the data allow.")


def tuning_section(root: Path, df: pd.DataFrame, controllers: list[str]) -> dict | None:
    """The section's context, or None when the sweep ran no tuned preset with a record."""
    records = load_records(root)
    if not records:
        return None
    colors = F.colors([r["controller"] for r in records])
    eval_seeds = sorted({int(s) for s in df["seed"].dropna()}) if "seed" in df else []
    train_seeds = sorted({s for r in records for s in r["train"]["seeds"]})
    with F.style():
        figs = [pareto_figure(records, EFFORT, "pareto-effort", colors),
                pareto_figure(records, CHATTER, "pareto-chatter", colors)]
    return {
        "protocol": protocol(records),
        "eval_seeds": eval_seeds, "train_seeds": train_seeds,
        "disjoint": not (set(eval_seeds) & set(train_seeds)),
        "studies": [{"controller": r["controller"], "completed": r["budget"]["completed"],
                     "best_trial": r["best"]["trial"], "gains": gains_table(r)} for r in records],
        "held_out": [held_out(df, r) for r in records],
        "figs": figs,
        "records": [{k: r[k] for k in ("controller", "budget", "space")} for r in records],
    }
