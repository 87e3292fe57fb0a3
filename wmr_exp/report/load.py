"""Reading a sweep folder: ``metrics.parquet``, the runs' configs, provenance and series.

Only files the sweep wrote are read. A missing, empty or corrupt *sweep-level* file raises
:class:`ReportInputError` whose message is one line naming the file; a run whose own
files cannot be read is recorded (``Sweep.problems``) and shown in the report instead.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

from .errors import ReportInputError

try:  # the C loader is ~10x faster; the pure-Python one gives the same result
    _YamlLoader = yaml.CSafeLoader
except AttributeError:  # pragma: no cover - depends on how PyYAML was built
    _YamlLoader = yaml.SafeLoader

from ..names import CONFIG, HYDRA_DIR, MULTIRUN, PROVENANCE
from ..names import SUMMARY as METRICS_FILE
from ..names import TIMESERIES as SERIES_FILE
REQUIRED = ("run_dir", "status")
MAX_MULTIRUN_BYTES = 4 << 20
#: Columns collect() writes that are not overrides (besides the metrics).
NON_OVERRIDE = {"run_dir", "run_id", "status", "error", "controller_name", "wall_time", "stochastic", "t_onset",
                "dist_frac"}


def metric_names() -> tuple[str, ...]:
    # imported here, not at the top: the figure workers read series and need none of scipy
    from ..core.metrics import METRIC_NAMES

    return METRIC_NAMES
#: Swept keys whose values name a scenario by themselves (others are shown as key=value).
SELF_NAMED = ("disturbance", "trajectory")
#: Series the figures use.
SERIES_COLUMNS = ("t", "x", "y", "x_ref", "y_ref", "x_e", "y_e", "theta_e", "v", "omega", "v_c", "omega_c",
                  "tau_1", "tau_2", "s_1", "s_2", "xi_0", "xi_1", "xi_2", "d_hat", "d_1", "d_2")
#: Signals of the loops' own read for the figures (both loops of a run together).
MAX_OWN_SIGNALS = 64


@dataclass
class Sweep:
    """A sweep's table and what the report needs to know about its layout."""

    root: Path
    name: str
    df: pd.DataFrame                    # metrics.parquet, with a "controller_label" and "scenario" column
    override_keys: list[str]            # every override column, as collect() wrote them
    scenario_keys: list[str]            # swept keys other than controller and seed (> 1 value)
    fixed: dict[str, str]               # override keys with a single value in the whole sweep
    controllers: list[str]              # controller labels, in the sweep's declared order
    scenarios: list[str]                # scenario labels, in the sweep's declared order
    seeds: list[int]
    declared: dict[str, list[str]] = field(default_factory=dict)  # key -> values as the sweep listed them
    reference: str = "paper"            # the controller the report centres on (report.reference)
    claims: bool = True                 # whether the paper's claims are checked (report.claims)
    verdict_runs: bool = False          # report.verdict_runs: run the verdicts' extra runs when missing
    problems: list[dict] = field(default_factory=list)  # unreadable run files: {run_dir, file, reason}

    def problem(self, run_dir: str, file: str, reason: str) -> None:
        """Record an unreadable file once (the first reason given for it)."""
        if any(p["run_dir"] == run_dir and p["file"] == file for p in self.problems):
            return
        self.problems.append({"run_dir": run_dir, "file": file, "reason": one_line(reason)})


def one_line(text: str, limit: int = 300) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _is_nan(value) -> bool:
    return isinstance(value, float) and math.isnan(value)


def _natural_key(value: str):
    try:
        return (0, float(value), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(value))


def check_input(root: Path) -> Path:
    """Quick checks of the sweep folder and its metrics.parquet (before the heavy imports)."""
    root = Path(root)
    if not root.exists():
        raise ReportInputError(f"{root}: no such sweep folder")
    if not root.is_dir():
        raise ReportInputError(f"{root}: not a folder (give the sweep folder that holds {METRICS_FILE})")
    path = root / METRICS_FILE
    if not path.exists():
        raise ReportInputError(f"{path}: missing (build it with: python -m wmr_exp.experiment.sweep.collect {root})")
    if path.stat().st_size == 0:
        raise ReportInputError(f"{path}: empty file (rebuild it with: python -m wmr_exp.experiment.sweep.collect {root})")
    try:
        pq.read_metadata(path)
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise ReportInputError(f"{path}: corrupt, not a readable parquet file ({one_line(exc, 120)})") from None
    return path


def read_metrics(root: Path) -> pd.DataFrame:
    """``metrics.parquet`` of a sweep, or ReportInputError naming what is wrong with it."""
    path = check_input(root)
    try:
        df = pq.read_table(path).to_pandas()
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise ReportInputError(f"{path}: corrupt, not a readable parquet file ({one_line(exc, 120)})") from None
    missing = [c for c in REQUIRED if c not in df.columns]
    if missing:
        raise ReportInputError(f"{path}: missing column(s) {', '.join(missing)}")
    if not len(df):
        raise ReportInputError(f"{path}: no runs in it")
    return df


def _override_keys(df: pd.DataFrame) -> list[str]:
    cols = list(df.columns)
    if "run_id" in cols:  # collect() writes run_dir, the overrides, then run_id, status, ...
        keys = cols[1: cols.index("run_id")]
    else:
        skip = NON_OVERRIDE | set(metric_names())
        keys = [c for c in cols if c not in skip and not c.startswith("drawn_")
                and not pd.api.types.is_float_dtype(df[c])]
    if "seed" in df.columns and "seed" not in keys:
        keys.append("seed")
    return [k for k in keys if k != "run_dir"]


def read_multirun(root: Path) -> dict:
    """The sweep's multirun.yaml (the config of the command that last ran it); {} if unreadable."""
    path = root / MULTIRUN
    try:
        if not path.is_file() or path.stat().st_size > MAX_MULTIRUN_BYTES:
            return {}
        cfg = yaml.load(path.read_text(), Loader=_YamlLoader) or {}
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return {}
    return cfg if isinstance(cfg, dict) else {}


def _declared_order(cfg: dict) -> dict[str, list[str]]:
    """The values of each swept key in the order the sweep listed them (multirun.yaml)."""
    hydra = cfg.get("hydra", {}) if isinstance(cfg, dict) else {}
    items = []
    params = ((hydra.get("sweeper") or {}).get("params") or {})
    if isinstance(params, dict):
        items += [(str(k), str(v)) for k, v in params.items()]
    task = ((hydra.get("overrides") or {}).get("task") or [])
    for o in task if isinstance(task, list) else []:
        key, sep, value = str(o).partition("=")
        if sep:
            items.append((key, value))
    order: dict[str, list[str]] = {}
    for key, value in items:
        key = key.lstrip("+~")
        if re.match(r"^\w+\(", value):  # range(...), choice(...): no literal order
            continue
        order[key] = [v.strip() for v in value.strip("[]").split(",") if v.strip()]
    return order


def _ordered(values, declared: list[str] | None) -> list[str]:
    values = list(dict.fromkeys(values))
    rank = {v: i for i, v in enumerate(declared or [])}
    return sorted(values, key=lambda v: (rank.get(v, len(rank)), _natural_key(v)))


def _as_str(series: pd.Series) -> pd.Series:
    return series.astype("string").fillna("?").astype(str)


def load_sweep(root: Path, reference: str | None = None, claims: str | None = None) -> Sweep:
    """The sweep in ``root``; ``reference`` and ``claims`` override the recorded report.* settings."""
    from .settings import check_claims, choose_reference, from_multirun, merged, show_claims

    root = Path(root)
    df = read_metrics(root)
    multirun = read_multirun(root)
    settings = merged(from_multirun(multirun), reference, claims)
    check_claims(settings.claims)
    df = df.copy()
    df["run_dir"] = _as_str(df["run_dir"])
    df["status"] = _as_str(df["status"])
    problems = []
    for c in metric_names():
        if c in df:
            numbers = pd.to_numeric(df[c], errors="coerce").astype("float64")
            wrong = numbers.isna() & df[c].notna() & ~df[c].map(_is_nan)
            if wrong.any():  # reported, not silently missing
                first = wrong.idxmax()
                problems.append({"run_dir": str(df.at[first, "run_dir"]), "file": METRICS_FILE, "reason": one_line(
                    f"column {c} holds {int(wrong.sum())} value(s) that are not numbers (e.g. "
                    f"{one_line(repr(df.at[first, c]), 40)} in {df.at[first, 'run_dir']}): shown as missing")})
            df[c] = numbers
        else:
            df[c] = np.nan
    if "seed" in df:
        df["seed"] = pd.to_numeric(df["seed"], errors="coerce").astype("Int64")
    else:
        df["seed"] = pd.array([0] * len(df), dtype="Int64")
    if "error" not in df:
        df["error"] = ""
    df["error"] = df["error"].astype("string").fillna("").astype(str)
    keys = _override_keys(df)
    declared = _declared_order(multirun)
    for k in keys:
        if k != "seed":
            df[k] = _as_str(df[k])
    swept = [k for k in keys if k != "seed" and not k.startswith(("sweep", "hydra"))]
    fixed = {k: str(df[k].iloc[0]) for k in swept if df[k].nunique(dropna=False) == 1}
    varying = [k for k in swept if k not in fixed]
    ctrl_keys = [k for k in varying if k == "controller" or k.startswith(("controller.", "controller/"))]
    scenario_keys = [k for k in varying if k not in ctrl_keys]

    if "controller" in df.columns:
        label = _as_str(df["controller"])
    elif "controller_name" in df.columns:
        label = _as_str(df["controller_name"])
    else:
        label = pd.Series(["?"] * len(df), index=df.index)
    for k in (k for k in ctrl_keys if k != "controller"):
        label = label + " [" + k.split(".")[-1].split("/")[-1] + "=" + df[k] + "]"
    df["controller_label"] = label
    if len(scenario_keys) == 1 and scenario_keys[0] in SELF_NAMED:
        df["scenario"] = df[scenario_keys[0]]
    elif scenario_keys:
        short = {k: k.split(".")[-1].split("/")[-1] for k in scenario_keys}
        df["scenario"] = [", ".join(f"{short[k]}={v}" for k, v in zip(scenario_keys, vals))
                          for vals in zip(*(df[k] for k in scenario_keys))]
    else:
        df["scenario"] = "all runs"

    controllers = _ordered(df["controller_label"], declared.get("controller"))
    ref = choose_reference(settings.reference, controllers)
    controllers.remove(ref)   # the reference first
    controllers.insert(0, ref)
    names = set(controllers) | (set(_as_str(df["controller_name"])) if "controller_name" in df else set())
    if scenario_keys:
        # declared order of each key, lexicographically over the keys
        ranks = {}
        for k in scenario_keys:
            vals = _ordered(df[k], declared.get(k))
            ranks[k] = {v: i for i, v in enumerate(vals)}
        first = df.drop_duplicates("scenario")
        order = sorted(first.index, key=lambda i: tuple(ranks[k][df.at[i, k]] for k in scenario_keys))
        scenarios = [df.at[i, "scenario"] for i in order]
    else:
        scenarios = ["all runs"]
    seeds = sorted(int(s) for s in df["seed"].dropna().unique())
    name = sweep_name(root, df)
    df = df.sort_values("run_dir", kind="stable").reset_index(drop=True)
    return Sweep(root=root, name=name, df=df, override_keys=keys, scenario_keys=scenario_keys, fixed=fixed,
                 controllers=controllers, scenarios=scenarios, seeds=seeds, declared=declared, reference=ref,
                 claims=show_claims(settings.claims, sorted(names)), verdict_runs=settings.verdict_runs,
                 problems=problems)


def read_yaml(path: Path):
    return yaml.load(path.read_text(), Loader=_YamlLoader)


def run_config(root: Path, run_dir: str) -> dict | None:
    """The run's resolved config (``config.yaml``, else Hydra's ``.hydra/config.yaml``)."""
    for rel in (CONFIG, f"{HYDRA_DIR}/config.yaml"):
        path = root / run_dir / rel
        if path.exists():
            try:
                cfg = read_yaml(path)
                return cfg if isinstance(cfg, dict) else None
            except (OSError, yaml.YAMLError):
                continue
    return None


def sweep_name(root: Path, df: pd.DataFrame) -> str:
    """``sweep.name`` from the first run's config that has one, else the folder's name."""
    for run_dir in df["run_dir"].head(3):
        cfg = run_config(root, run_dir) or {}
        sweep = cfg.get("sweep")
        if isinstance(sweep, dict) and sweep.get("name"):
            return str(sweep["name"])
    return root.resolve().name


def run_provenance(root: Path, run_dir: str) -> dict | None:
    path = root / run_dir / PROVENANCE
    try:
        data = json.loads(path.read_text())
        return data if isinstance(data, dict) else None
    except (OSError, ValueError):
        return None


class SeriesError(Exception):
    """A run's series cannot be read: ``file`` (relative to the sweep) and ``reason``."""

    def __init__(self, file: str, reason: str):
        super().__init__(f"{file}: {reason}")
        self.file, self.reason = file, reason


def read_series(root: Path, run_dir: str) -> pd.DataFrame:
    """The run's series (the columns the figures need, float64); SeriesError if unreadable."""
    return read_series_and_loops(root, run_dir)[0]


def read_series_and_loops(root: Path, run_dir: str) -> tuple[pd.DataFrame, dict]:
    """The run's series (the columns the figures need and the signals its loops declare of their
    own, float64) and what its loops log (:func:`wmr_exp.experiment.io.run_files.read_loop_outputs`:
    ``{}`` for a series written without that record); SeriesError if unreadable."""
    from ..experiment.io.run_files import LOOPS_KEY, parse_loop_outputs

    path = Path(root) / run_dir / SERIES_FILE
    rel = f"{run_dir}/{SERIES_FILE}"
    if not path.exists():
        raise SeriesError(rel, "missing")
    if path.stat().st_size == 0:
        raise SeriesError(rel, "empty file")
    try:
        schema = pq.read_schema(path)
        loops = parse_loop_outputs((schema.metadata or {}).get(LOOPS_KEY.encode()), rel)
        own = [s["name"] for rec in loops.values() for s in rec["signals"]][:MAX_OWN_SIGNALS]
        cols = [c for c in SERIES_COLUMNS if c in schema.names] + [c for c in own if c in schema.names]
        if "t" not in cols:
            raise SeriesError(rel, "no column t")
        df = pq.read_table(path, columns=cols, use_threads=False).to_pandas()
    except (pa.ArrowException, OSError, ValueError) as exc:
        raise SeriesError(rel, f"corrupt, not a readable parquet file ({one_line(exc, 120)})") from None
    if not len(df):
        raise SeriesError(rel, "no rows")
    for c in SERIES_COLUMNS:
        if c not in df:
            df[c] = np.nan
    return df.astype("float64"), loops


def finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False
