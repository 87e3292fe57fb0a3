"""The ``tune`` config node: one protocol for every controller (conf/tune/protocol.yaml).

Budget (``n_trials``), the TPE sampler's seed, the training set (named scenarios x seeds,
each scenario a list of overrides) and the objective's terms. Training seeds start at
:data:`TRAIN_SEED_MIN`; every evaluation sweep uses seeds below it, and a run of a tuned
preset on one of the seeds it was tuned on is refused (:func:`wmr_exp.experiment.config.validate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ...core.metrics import METRIC_NAMES
from ..config import ConfigError, check_dataclass
from ...core.fields import num

TRAIN_SEED_MIN = 1000  # training seeds are >= this; evaluation seeds (conf/sweep, seed=...) below
RESERVED = ("disturbance", "seed", "scenario")  # set by the training set; not on a tune command line
SWEEPER = "hydra/sweeper=wmr_exp_tune"  # the Optuna study (conf/tune/protocol.yaml says why an override)


@dataclass
class Objective:
    """J_run = sum_m terms[m] * metric m of an ok run; ``penalty`` for a diverged, lost or failed run."""

    terms: dict
    penalty: float


@dataclass
class TuneConfig:
    n_trials: int = num(100, ge=1, integer=True)
    seed: int = num(0, ge=0, integer=True)
    batch: int = num(2, ge=1, integer=True)
    trial: int | None = num(None, ge=0, integer=True, optional=True)
    parts: list = field(default_factory=lambda: ["inner"])
    fixed: list = field(default_factory=list)
    scenarios: dict = field(default_factory=dict)
    seeds: list = field(default_factory=list)
    objective: Objective = None

    @property
    def train_runs(self) -> list[tuple[str, list[str], int]]:
        """(folder name, overrides, seed) of every training run, scenarios x seeds."""
        return [(f"{name},seed={seed}", list(ovs), seed) for name, ovs in self.scenarios.items()
                for seed in self.seeds]


def _objective(data) -> Objective:
    if not isinstance(data, dict):
        raise ConfigError("tune.objective", data, "must be a mapping with terms and penalty")
    for key in data:
        if key not in ("terms", "penalty"):
            raise ConfigError(f"tune.objective.{key}", data[key], "unknown key; allowed: terms, penalty")
    terms = data.get("terms")
    if not isinstance(terms, dict) or not terms:
        raise ConfigError("tune.objective.terms", terms, "must map metric names to weights")
    for name, w in terms.items():
        if name not in METRIC_NAMES:
            raise ConfigError(f"tune.objective.terms.{name}", w, f"not a metric; allowed: {', '.join(METRIC_NAMES)}")
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not math.isfinite(w) or w < 0:
            raise ConfigError(f"tune.objective.terms.{name}", w, "must be a number >= 0")
    pen = data.get("penalty")
    if isinstance(pen, bool) or not isinstance(pen, (int, float)) or not math.isfinite(pen) or pen <= 0:
        raise ConfigError("tune.objective.penalty", pen, "must be a number > 0")
    return Objective({k: float(v) for k, v in terms.items()}, float(pen))


def tune_config(cfg: dict) -> TuneConfig:
    """Validate the ``tune`` node of a composed config (plain dict)."""
    data = cfg.get("tune")
    if not isinstance(data, dict):
        raise ConfigError("tune", data, "select a controller to tune: +tune=NAME (conf/tune/)")
    train = data.get("train")
    if not isinstance(train, dict) or set(train) - {"scenarios", "seeds"}:
        raise ConfigError("tune.train", train, "must be a mapping with scenarios and seeds")
    scen, seeds = train.get("scenarios"), train.get("seeds")
    if not isinstance(scen, dict) or not scen:
        raise ConfigError("tune.train.scenarios", scen, "must map scenario names to lists of overrides")
    for name, ovs in scen.items():
        if not isinstance(ovs, list) or not all(isinstance(o, str) and "=" in o for o in ovs):
            raise ConfigError(f"tune.train.scenarios.{name}", ovs, "must be a list of key=value overrides")
        if any(c in str(name) for c in "/=,"):
            raise ConfigError("tune.train.scenarios", name, "a scenario name may not contain / = or ,")
    if not isinstance(seeds, list) or not seeds or len(set(map(str, seeds))) != len(seeds):
        raise ConfigError("tune.train.seeds", seeds, "must be a non-empty list of distinct seeds")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < TRAIN_SEED_MIN:
            raise ConfigError("tune.train.seeds", s, f"training seeds are whole numbers >= {TRAIN_SEED_MIN} "
                                                     f"(evaluation seeds are below it)")
    fixed = data.get("fixed") or []
    if not isinstance(fixed, list):
        raise ConfigError("tune.fixed", fixed, "must be a list of controller keys")
    parts = data.get("parts") or ["inner"]
    if not isinstance(parts, list) or not parts or set(parts) - {"outer", "inner"}:
        raise ConfigError("tune.parts", parts, "must be a list of outer, inner")
    rest = {k: v for k, v in data.items() if k not in ("train", "objective", "fixed", "parts")}
    for key in ("scenarios", "seeds"):
        if key in rest:
            raise ConfigError(f"tune.{key}", rest[key], f"belongs under tune.train.{key}")
    tc = check_dataclass(TuneConfig, rest, "tune")
    tc.fixed, tc.parts, tc.scenarios, tc.seeds = list(fixed), list(parts), scen, list(seeds)
    tc.objective = _objective(data.get("objective"))
    return tc
