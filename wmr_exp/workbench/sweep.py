"""A sweep folder in Python: :func:`load_sweep` -> :class:`Sweep`, one :class:`Run` a row.

The reading is the report's (:mod:`wmr_exp.report.load`, bounded through
:mod:`wmr_exp.untrusted`): the same table, labels and order the report shows. A run's resolved
config, provenance and time series are read from its folder only when asked for. Nothing is
written.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field, fields
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pandas as pd

from ..names import SUMMARY
from ..report import load
from ..report.errors import ReportInputError


class Run:
    """One run of a sweep: its row of :attr:`Sweep.metrics` and its folder, read when asked.

    Parameters
    ----------
    sweep : Sweep
        The sweep it belongs to.
    row : pandas.Series
        Its row of :attr:`Sweep.metrics`.
    """

    def __init__(self, sweep: "Sweep", row: pd.Series):
        self.sweep, self.row = sweep, row

    run_dir = property(lambda self: str(self.row["run_dir"]), doc="Folder, relative to the sweep's.")
    run_id = property(lambda self: str(self.row.get("run_id", "") or ""), doc="Identity of config and code.")
    status = property(lambda self: str(self.row["status"]), doc="ok, diverged, lost or failed.")
    controller = property(lambda self: str(self.row["controller_label"]), doc="Controller label.")
    scenario = property(lambda self: str(self.row["scenario"]), doc="Scenario label.")
    seed = property(lambda self: None if pd.isna(self.row["seed"]) else int(self.row["seed"]), doc="Seed.")

    @property
    def path(self) -> Path:
        """The run's folder."""
        return self.sweep.root / self.run_dir

    @property
    def metrics(self) -> dict[str, float]:
        """The run's metrics (SPEC §6), float: NaN where not applicable, inf where never."""
        return {m: float(self.row[m]) for m in load.metric_names()}

    def config(self) -> dict:
        """The resolved config (``config.yaml``, else ``.hydra/config.yaml``); {} when unreadable."""
        return self.sweep.config(self.run_dir)

    def provenance(self) -> dict:
        """``provenance.json`` (code version, environment, overrides, run_id, code_hash); {} when unreadable."""
        return self.sweep.provenance(self.run_dir)

    def timeseries(self, columns=None) -> pd.DataFrame:
        """The run's series (``timeseries.parquet``: SPEC §7 columns, SI units).

        Parameters
        ----------
        columns : list of str, optional
            Only these columns (those present); all by default.

        Raises
        ------
        wmr_exp.report.load.SeriesError
            The file is missing, empty, corrupt, too large or outside the sweep folder.
        """
        return load.read_series_table(self.sweep.root, self.run_dir, columns).to_pandas()

    def __repr__(self) -> str:
        return f"Run({self.run_dir!r}, {self.status})"


@dataclass
class Sweep(load.Sweep):
    """A sweep's results: the report's view of the sweep (:class:`wmr_exp.report.load.Sweep`:
    ``root``, ``name``, ``df``, ``controllers``, ``scenarios``, ``seeds``, ``scenario_keys``,
    ``fixed``, ``reference``, ``problems``) and lazy access to each run's folder.

    ``df`` (also :attr:`metrics`) is ``metrics.parquet``, one row a run, sorted by ``run_dir``,
    with ``controller_label`` (the controller, with any swept ``controller.*`` key) and
    ``scenario`` (the swept keys other than controller and seed) added.
    """

    cache: dict = field(default_factory=dict, repr=False)

    @property
    def metrics(self) -> pd.DataFrame:
        """``metrics.parquet`` as the report reads it (the same frame as ``df``)."""
        return self.df

    @property
    def date(self) -> datetime:
        """When ``metrics.parquet`` was last written (the sweep's last aggregation), UTC."""
        return datetime.fromtimestamp((self.root / SUMMARY).stat().st_mtime, tz=timezone.utc)

    @property
    def status_counts(self) -> dict[str, int]:
        """Runs by status."""
        return {str(k): int(v) for k, v in self.df["status"].value_counts().sort_index().items()}

    def provenance_values(self, key: str, limit: int | None = None) -> Counter:
        """How many runs record each value of provenance key ``key`` (``git_commit``,
        ``code_hash``, ...); a run without it counts as "unknown". ``limit``: look at that many
        runs at most, spread evenly over the sweep."""
        dirs = list(self.df["run_dir"])
        if limit is not None and len(dirs) > limit:
            dirs = [dirs[i] for i in np.unique(np.linspace(0, len(dirs) - 1, limit).round().astype(int))]
        return Counter(str(self.provenance(rd).get(key, "unknown")) for rd in dirs)

    def commit(self, limit: int | None = None) -> str:
        """The git commit of the runs (``provenance.json``); "mixed (N)" when N differ, "unknown" if none."""
        commits = [c for c in self.provenance_values("git_commit", limit) if c not in ("unknown", "None")]
        return commits[0] if len(commits) == 1 else (f"mixed ({len(commits)})" if commits else "unknown")

    def select(self, controller=None, scenario=None, status=None, seed=None, where: dict | None = None,
               **overrides) -> pd.DataFrame:
        """The rows of :attr:`metrics` that match every filter given.

        Parameters
        ----------
        controller, scenario, status, seed : value or list of values, optional
            Controller label, scenario label, status, seed.
        where : dict, optional
            Other columns by name, e.g. ``{"sim.duration": "6"}`` (compared as text).
        **overrides
            Columns whose names are Python names, e.g. ``disturbance="step"``.

        Examples
        --------
        >>> sweep.select(controller="paper", status="ok", disturbance=["none", "step"])  # doctest: +SKIP
        """
        df = self.df
        mask = pd.Series(True, index=df.index)
        wanted = {"controller_label": controller, "scenario": scenario, "status": status, "seed": seed,
                  **(where or {}), **overrides}
        for col, value in wanted.items():
            if value is None:
                continue
            if col not in df:
                raise KeyError(f"{col!r}: no such column; the sweep's keys: {', '.join(self.override_keys)}")
            values = value if isinstance(value, (list, tuple, set)) else [value]
            mask &= df[col].astype("string").isin([str(v) for v in values]).fillna(False).astype(bool)
        return df[mask]

    def runs(self, **filters) -> list[Run]:
        """The runs :meth:`select` picks, as :class:`Run` objects."""
        return [Run(self, row) for _, row in self.select(**filters).iterrows()]

    def run(self, key) -> Run:
        """One run by its row number, its folder (``run_dir``) or its ``run_id``."""
        if isinstance(key, (int, np.integer)):
            return Run(self, self.df.iloc[int(key)])
        for col in ("run_dir", "run_id"):
            hit = self.df.index[self.df[col].astype("string") == str(key)] if col in self.df else []
            if len(hit):
                return Run(self, self.df.loc[hit[0]])
        raise KeyError(f"{key!r}: no run of {self.name} has this run_dir or run_id")

    def config(self, run_dir: str) -> dict:
        """The resolved config of run ``run_dir`` (read once; {} when unreadable)."""
        key = ("config", run_dir)
        if key not in self.cache:
            self.cache[key] = load.run_config(self.root, run_dir) or {}
        return self.cache[key]

    def provenance(self, run_dir: str) -> dict:
        """``provenance.json`` of run ``run_dir`` (read once; {} when unreadable)."""
        key = ("provenance", run_dir)
        if key not in self.cache:
            self.cache[key] = load.read_provenance(self.root, run_dir)[0] or {}
        return self.cache[key]

    def __iter__(self):
        return iter(self.runs())

    def __len__(self) -> int:
        return len(self.df)

    def __repr__(self) -> str:
        counts = ", ".join(f"{n} {s}" for s, n in self.status_counts.items())
        return f"<Sweep {self.name!r}: {len(self)} runs ({counts}) in {self.root}>"


def load_sweep(path) -> Sweep:
    """Load a sweep folder's results, read as the report reads them.

    Parameters
    ----------
    path : str or path-like
        The sweep folder: the one holding ``metrics.parquet`` and the run folders (e.g.
        ``outputs/sweeps/disturbance``).

    Returns
    -------
    Sweep
        ``.metrics`` (pandas DataFrame, one row a run), ``.controllers``, ``.scenarios``,
        ``.seeds``, ``.name``, ``.date``; ``.select(...)`` / ``.runs(...)`` pick runs,
        ``.run(key).config()`` / ``.timeseries()`` read one run's folder on demand.

    Raises
    ------
    wmr_exp.report.ReportInputError
        No such folder, or its ``metrics.parquet`` is missing, empty, corrupt or too large
        (one line naming the file).

    Examples
    --------
    >>> import wmr_exp
    >>> sweep = wmr_exp.load_sweep("outputs/sweeps/disturbance")  # doctest: +SKIP
    >>> sweep.metrics.groupby("controller_label")["iae_pos_post"].median()  # doctest: +SKIP
    >>> sweep.runs(controller="paper", disturbance="step")[0].timeseries(["t", "x_e"])  # doctest: +SKIP
    """
    base = load.load_sweep(Path(path))
    return Sweep(**{f.name: getattr(base, f.name) for f in fields(base)})


__all__ = ["Run", "Sweep", "load_sweep", "ReportInputError"]
