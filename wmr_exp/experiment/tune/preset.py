"""After a study: the tuned preset and its record (``outputs/tuned/NAME.*``).

- ``NAME.yaml``: the controller config with the best gains (of the trials and the preset's own
  defaults, evaluated on the same training runs: tuning never hands back worse gains), selectable as
  ``controller=tuned/NAME``; its ``tuned`` node names the training seeds, which a run of the
  preset refuses (evaluation is on held-out seeds);
- ``NAME.trials.parquet``: the trial history (gains, objective, each term's mean, statuses);
- ``NAME.json``: the protocol (objective, budget, sampler and its seed, training scenarios and
  seeds, the search space), the default gains' objective on the same training runs, the best
  trial, and the code version.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import yaml

from ...names import TRIAL, TUNED_DIR
from ..identity import code_hash
from ..io.run_files import atomic_write_bytes, write_json
from ..provenance import code_version, environment, package_version
from .protocol import tune_config
from .space import search_space, value_at
from .trial import run_trial

STORAGE = "study.log"  # the study's Optuna journal (hydra_plugins/wmr_exp_tuner)

TUNED_SUFFIX = "_tuned"     # controller.name of a tuned preset
DEFAULT_DIR = "default"     # in the study folder: the default gains on the training runs
HISTORY = ".trials.parquet"
RECORD = ".json"


def trials(study_dir: Path) -> list[dict]:
    """The records of this study's finished trials (``trial_<n>/trial.json``), by number."""
    out = []
    for path in Path(study_dir).glob(f"trial_*/{TRIAL}"):
        rec = json.loads(path.read_text())
        if isinstance(rec, dict) and isinstance(rec.get("trial"), int):
            out.append(rec)
    return sorted(out, key=lambda r: r["trial"])


def history(records: list[dict]) -> pd.DataFrame:
    rows = []
    for r in records:
        rows.append({"trial": r["trial"], **r["params"],
                     **{k: r[k] for k in r if k not in ("trial", "params", "runs", "controller")}})
    return pd.DataFrame(rows).sort_values("trial", kind="stable").reset_index(drop=True)


def _set(node: dict, key: str, value) -> None:
    parts = key.split(".")[1:]  # below controller.
    for p in parts[:-1]:
        node = node[p]
    node[parts[-1]] = value


def write_preset(study_dir: Path, cfg: dict, task_overrides: list[str], out_dir: Path | str = TUNED_DIR,
                 searchpath: list[str] = ()) -> Path:
    """Write NAME.yaml, NAME.trials.parquet and NAME.json for the study in ``study_dir``.

    ``cfg`` is the study's resolved config (without the hydra node) and ``task_overrides`` its
    command line's task overrides, from which the default gains are run on the training set;
    ``searchpath``: its ``hydra.searchpath=...`` overrides (a preset from a package of one's own),
    repeated in the commands the header names."""
    tc = tune_config(cfg)
    space = search_space(cfg)
    recs = trials(study_dir)
    if not recs:
        raise FileNotFoundError(f"{study_dir}: no trial records ({TRIAL})")
    hist = history(recs)
    best = min(recs, key=lambda r: (r["objective"] if math.isfinite(r["objective"]) else math.inf, r["trial"]))
    default_value, default_rec = run_trial(Path(study_dir) / DEFAULT_DIR, task_overrides, cfg, None)
    if default_value < best["objective"]:  # no trial beat the preset's own gains: keep them
        best = {**default_rec, "trial": DEFAULT_DIR}
    name = cfg["controller"]["name"]
    ctrl = {k: v for k, v in cfg["controller"].items() if k != "tuned"}
    for key, value in best["params"].items():
        _set(ctrl, key, float(value))
    ctrl["name"] = name + TUNED_SUFFIX
    ctrl["tuned"] = {"of": name, "trial": best["trial"], "n_trials": tc.n_trials,
                     "objective": best["objective"], "default_objective": default_value,
                     "train_seeds": list(tc.seeds), "record": name + RECORD}
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    which = "the default gains: no trial beat them" if best["trial"] == DEFAULT_DIR else f"trial {best['trial']}"
    sp = "".join(f"'{o}' " for o in searchpath)
    head = (f"# {name}, tuned: python -m wmr_exp {sp}+tune={name} (do not edit; re-tune instead).\n"
            f"# Use it: python -m wmr_exp {sp}controller=tuned/{name}\n"
            f"# Searched ({', '.join(tc.parts)} loop): {', '.join(space)}; the other keys are the preset's.\n"
            f"# Best of {len(recs)} trials and the default gains ({which}): training objective "
            f"{best['objective']:.6g}, default gains {default_value:.6g}.\n"
            f"# Trials: {name}{HISTORY}; protocol, seeds and code version: {name}{RECORD}; "
            f"the study: optuna-dashboard {Path(study_dir) / STORAGE}\n")
    atomic_write_bytes(out / f"{name}.yaml", (head + yaml.safe_dump(ctrl, sort_keys=False)).encode())
    tmp = out / f"{name}{HISTORY}.tmp"
    hist.to_parquet(tmp, index=False)
    tmp.replace(out / f"{name}{HISTORY}")
    record = {
        "controller": name, "preset": f"controller=tuned/{name}", "study_dir": str(study_dir),
        "budget": {"n_trials": tc.n_trials, "completed": len(recs), "batch": tc.batch},
        "sampler": {"name": "TPE (optuna, ask and tell: hydra/sweeper=wmr_exp_tune)", "seed": tc.seed,
                    "storage": str(Path(study_dir) / STORAGE)},
        "searched": {"parts": tc.parts, "keys": list(space)},
        "objective": {"terms": tc.objective.terms, "penalty": tc.objective.penalty,
                      "formula": "mean over training runs of sum(weight * metric) (ok runs), "
                                 "penalty (diverged, lost, failed runs)"},
        "train": {"scenarios": tc.scenarios, "seeds": list(tc.seeds),
                  "horizon_s": cfg.get("sim", {}).get("duration")},
        "space": {k: {"low": g.low, "high": g.high, "scale": g.scale, "unit": g.unit} for k, g in space.items()},
        "fixed": {k: value_at(cfg, k) for k in tc.fixed},
        "default": {k: v for k, v in default_rec.items() if k != "runs"},
        "best": {k: v for k, v in best.items() if k != "runs"},
        "code": {**code_version(), "code_hash": code_hash(),
                 "optuna": package_version("optuna")},
        "environment": environment(),
    }
    write_json(out / f"{name}{RECORD}", record)
    return out / f"{name}.yaml"

