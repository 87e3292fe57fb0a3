"""Reading a sweep folder: ``metrics.parquet``, the runs' configs, provenance and series.

Only files the sweep wrote are read. A missing, empty or corrupt *sweep-level* file raises
:class:`ReportInputError` whose message is one line naming the file; a run whose own
files cannot be read is recorded (``Sweep.problems``) and shown in the report instead.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..names import CONFIG, HYDRA_DIR, MULTIRUN, PROVENANCE
from ..names import SUMMARY as METRICS_FILE
from ..names import TIMESERIES as SERIES_FILE
from ..untrusted import (MiB, Missing, Unsafe, check_rel, load_yaml_bounded, read_inside, read_parquet_bounded,
                         read_run_json, read_run_yaml)
from .errors import ReportInputError

#: what the report reads of a sweep folder at most (it is untrusted: wmr_exp.untrusted)
MAX_METRICS_BYTES, MAX_METRICS_ROWS = 256 * MiB, 1_000_000
MAX_RUN_FILE = MiB           # a run's config.yaml or provenance.json
MAX_SERIES_BYTES = 256 * MiB
#: the most controllers and scenarios one report compares (its pairs grow as the square; a larger
#: sweep is refused with one line before any work: report a part of it, or split it)
MAX_CONTROLLERS, MAX_SCENARIOS = 60, 400
REQUIRED = ("run_dir", "status")
MAX_MULTIRUN_BYTES = 16 * MiB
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
    _seen: set = field(default_factory=set, repr=False, compare=False)   # (run_dir, file) of problems

    def __post_init__(self) -> None:
        self._seen = {(p["run_dir"], p["file"]) for p in self.problems}

    def problem(self, run_dir: str, file: str, reason: str) -> None:
        """Record an unreadable file once (the first reason given for it)."""
        if (run_dir, file) in self._seen:   # a set: a damaged 10,000-run sweep has as many
            return
        self._seen.add((run_dir, file))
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
    path = _check_present(Path(root))
    _read_metrics_file(Path(root), columns=["run_dir"])
    return path


def _check_present(root: Path) -> Path:
    """The sweep folder's metrics.parquet, there and not empty; ReportInputError otherwise."""
    if not root.exists():
        raise ReportInputError(f"{root}: no such sweep folder")
    if not root.is_dir():
        raise ReportInputError(f"{root}: not a folder (give the sweep folder that holds {METRICS_FILE})")
    path = root / METRICS_FILE
    if not path.exists():
        raise ReportInputError(f"{path}: missing (build it with: python -m wmr_exp.experiment.sweep.collect {root})")
    if path.stat().st_size == 0:
        raise ReportInputError(f"{path}: empty file (rebuild it with: python -m wmr_exp.experiment.sweep.collect {root})")
    return path


def _read_metrics_file(root: Path, columns=None) -> pd.DataFrame:
    path = root / METRICS_FILE
    try:
        return read_parquet_bounded(METRICS_FILE, str(path), root=root, columns=columns, max_rows=MAX_METRICS_ROWS,
                                    max_bytes=MAX_METRICS_BYTES, pandas=True)
    except Unsafe as exc:
        raise ReportInputError(f"{path}: {one_line(_without(exc, str(path)), 200)}") from None


def _without(exc: Exception, prefix: str) -> str:
    text = str(exc)
    return text[len(prefix) + 2:] if text.startswith(prefix + ": ") else text


def read_metrics(root: Path) -> pd.DataFrame:
    """``metrics.parquet`` of a sweep, or ReportInputError naming what is wrong with it."""
    path = _check_present(Path(root))
    df = _read_metrics_file(Path(root))  # checked as it is read: no separate pass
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
    try:
        cfg = load_yaml_bounded(read_inside(root, MULTIRUN, MAX_MULTIRUN_BYTES), MULTIRUN) or {}
    except (Unsafe, ValueError):  # absent, not a regular file, too large, a bomb, not YAML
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
    for k in (k for k in ctrl_keys if k != "controller"):   # a run that does not set k ("?") keeps its label
        part = " [" + k.split(".")[-1].split("/")[-1] + "=" + df[k] + "]"
        label = label + part.where(df[k] != "?", "")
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
    for what, n, limit in (("controllers", len(controllers), MAX_CONTROLLERS),
                           ("scenarios", df["scenario"].nunique(), MAX_SCENARIOS)):
        if n > limit:
            raise ReportInputError(f"{root / METRICS_FILE}: {n} {what}, more than a report compares ({limit}, "
                                   f"wmr_exp.report.load.MAX_{what.upper()}): render a sweep of fewer")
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


def run_config(root: Path, run_dir: str) -> dict | None:
    """The run's resolved config (``config.yaml``, else Hydra's ``.hydra/config.yaml``), read
    bounded (wmr_exp.untrusted: inside the sweep, a regular file, no alias bomb); None if unreadable."""
    for rel in (CONFIG, f"{HYDRA_DIR}/config.yaml"):
        try:
            cfg = read_run_yaml(Path(root), run_dir, rel, cap=MAX_RUN_FILE)
        except (Unsafe, ValueError):
            continue
        return cfg if isinstance(cfg, dict) else None
    return None


def sweep_name(root: Path, df: pd.DataFrame) -> str:
    """``sweep.name`` from the first run's config that has one, else the folder's name."""
    for run_dir in df["run_dir"].head(3):
        cfg = run_config(root, run_dir) or {}
        sweep = cfg.get("sweep")
        if isinstance(sweep, dict) and sweep.get("name"):
            return str(sweep["name"])
    return root.resolve().name


def read_provenance(root: Path, run_dir: str) -> tuple[dict | None, str]:
    """(the run's provenance.json, read bounded like :func:`run_config`, "") or (None, why not:
    one line; "" when it is absent)."""
    try:
        data = read_run_json(Path(root), run_dir, PROVENANCE, cap=MAX_RUN_FILE)
    except Missing:
        return None, ""
    except (Unsafe, ValueError) as exc:
        return None, one_line(exc, 200)
    return (data, "") if isinstance(data, dict) else (None, "not a JSON object")


class SeriesError(Exception):
    """A run's series cannot be read: ``file`` (relative to the sweep) and ``reason``."""

    def __init__(self, file: str, reason: str):
        super().__init__(f"{file}: {reason}")
        self.file, self.reason = file, reason


def read_series_table(root: Path, run_dir: str, columns=None):
    """The ``columns`` of the run's series that exist (all when None), as a ``pyarrow.Table`` with ``t``, read
    bounded (inside the sweep, a regular file, rows, bytes and strings capped: wmr_exp.untrusted);
    SeriesError naming why not."""
    rel = f"{run_dir}/{SERIES_FILE}"
    try:
        check_rel(run_dir)
    except Unsafe as exc:
        raise SeriesError(rel, f"not read: the run folder is not inside the sweep ({exc})") from None
    path = Path(root) / run_dir / SERIES_FILE
    if not path.exists():
        raise SeriesError(rel, "missing")
    if path.stat().st_size == 0:
        raise SeriesError(rel, "empty file")
    try:
        table = read_parquet_bounded(rel, rel, root=Path(root), columns=None if columns is None else list(columns),
                                     max_bytes=MAX_SERIES_BYTES,
                                     use_threads=False)  # 2x cheaper for small files
    except Unsafe as exc:
        raise SeriesError(rel, _without(exc, rel)) from None
    if "t" not in table.column_names:
        raise SeriesError(rel, "no column t")
    if not table.num_rows:
        raise SeriesError(rel, "no rows")
    return table


def read_series(root: Path, run_dir: str) -> pd.DataFrame:
    """The run's series (the columns the figures need, float64; :func:`read_series_table`)."""
    table = read_series_table(root, run_dir, SERIES_COLUMNS)
    try:
        df = table.to_pandas()
        for c in SERIES_COLUMNS:
            if c not in df:
                df[c] = np.nan
        return df.astype("float64")
    except (TypeError, ValueError) as exc:
        raise SeriesError(f"{run_dir}/{SERIES_FILE}", f"a column is not numeric ({one_line(exc, 100)})") from None


def read_series_and_loops(root: Path, run_dir: str) -> tuple[pd.DataFrame, dict]:
    """The run's series (the columns the figures need and the signals its loops declare of their
    own, float64) and what its loops log (:func:`wmr_exp.experiment.io.run_files.read_loop_outputs`,
    read bounded from the file's footer: ``{}`` for a series written without that record);
    SeriesError if unreadable."""
    from ..experiment.io.run_files import LOOPS_KEY, parse_loop_outputs
    from ..untrusted import read_parquet_kv

    rel = f"{run_dir}/{SERIES_FILE}"
    try:
        loops, why = parse_loop_outputs(read_parquet_kv(rel, LOOPS_KEY, root=Path(root)), rel), ""
    except ValueError as exc:  # Unsafe too: an unreadable file is named by read_series_table as it says
        loops, why = {}, _without(exc, rel)
    own = [g["name"] for part in ("outer", "inner") for g in (loops.get(part) or {}).get("signals", [])]
    table = read_series_table(root, run_dir, [*SERIES_COLUMNS, *own[:MAX_OWN_SIGNALS]])
    if why:  # a readable series whose record of the loops is not
        raise SeriesError(rel, why)
    try:
        df = table.to_pandas()
        for c in SERIES_COLUMNS:
            if c not in df:
                df[c] = np.nan
        return df.astype("float64"), loops
    except (TypeError, ValueError) as exc:
        raise SeriesError(rel, f"a column is not numeric ({one_line(exc, 100)})") from None


def finite(x) -> bool:
    try:
        return math.isfinite(float(x))
    except (TypeError, ValueError):
        return False
