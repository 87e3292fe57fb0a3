"""A sweep's ``metrics.parquet`` re-derived from its runs and compared in full.

The table is rebuilt with the sweep's own collector (:func:`wmr_exp.experiment.sweep.collect.frame`)
from each archived run's ``metrics.json`` and ``.hydra/overrides.yaml``, then compared with the
archived one: the same columns in the same order and kinds, one row per archived run (no run
missing, added or repeated), and every cell equal (NaN equal to NaN): the override columns (the
report's controller and scenario labels), status, error, run_id and every metric.
"""

from __future__ import annotations

import math

from ..names import SUMMARY
from .guard import Limits, Unsafe, shown
from .index import OVERRIDES, RunView
from .ledger import Ledger

SHOWN_CELLS = 3  # differing rows quoted per column


def _kind(dtype) -> str:
    import pandas as pd

    if pd.api.types.is_bool_dtype(dtype):
        return "boolean"
    if pd.api.types.is_numeric_dtype(dtype):
        return "number"
    if pd.api.types.is_string_dtype(dtype) or dtype == object:
        return "text"
    return str(dtype)


def _cell(value):
    import pandas as pd

    if value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value)):
        return None
    return value.item() if hasattr(value, "item") else value


def _equal(a, b) -> bool:
    a, b = _cell(a), _cell(b)
    if a is None or b is None:
        return a is None and b is None
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b or (a == b and type(a) is type(b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return float(a) == float(b)
    return type(a) is type(b) and a == b


def check_summary(root, sweep: dict, runs: dict[str, RunView], limits: Limits, ledger: Ledger) -> None:
    """Compare ``sweeps/NAME/metrics.parquet`` with the table its runs' files give (see module)."""
    from ..experiment.sweep.collect import frame, override_columns_of

    name = f"{sweep['path']}/{SUMMARY}"
    mine = sorted((v for v in runs.values() if v.sweep == sweep["name"]), key=lambda v: v.run_dir)
    try:
        df = limits.parquet(root, name, max_rows=limits.max_entries, pandas=True)
    except Unsafe as exc:
        ledger.fail(name, str(exc))
        return
    if "run_dir" not in df.columns:
        ledger.fail(name, "no run_dir column")
        return
    unread = [v for v in mine if v.rec is None or v.overrides is None]
    for v in unread:
        ledger.fail(name, f"row {shown(v.run_dir, 60)} cannot be re-derived: its metrics.json or overrides are "
                          "unreadable")
    items = [(v.rec, override_columns_of(v.overrides), v.run_dir) for v in mine if v not in unread]
    want = frame(items, warn=lambda msg: None) if items else None
    dirs = df["run_dir"].astype("string").fillna("<missing>").astype(str)
    repeated = sorted(set(dirs[dirs.duplicated()]))
    if repeated:
        ledger.fail(name, f"{len(repeated)} runs have more than one row (e.g. {shown(repeated[0], 80)}): a row a run")
    if len(df) != len(mine):
        ledger.fail(name, f"{len(df)} rows for {len(mine)} archived runs")
    archived = set(dirs)
    for missing in sorted({v.run_dir for v in mine} - archived)[:SHOWN_CELLS]:
        ledger.fail(name, f"no row for the archived run {shown(missing, 80)}")
    for extra in sorted(archived - {v.run_dir for v in mine})[:SHOWN_CELLS]:
        ledger.fail(name, f"a row for {shown(extra, 80)}, which is not an archived run")
    if want is None:
        return
    if list(df.columns) != list(want.columns):
        gone = [c for c in want.columns if c not in df.columns]
        new = [c for c in df.columns if c not in want.columns]
        ledger.fail(name, "columns are not those the runs give (" + "; ".join(filter(None, [
            f"missing {', '.join(map(str, gone[:5]))}" if gone else "", f"extra {', '.join(map(str, new[:5]))}" if new
            else "", "" if gone or new else "in another order"])) + ")")
    overrides = {k for _, ov, _ in items for k in ov}
    a = df.assign(run_dir=dirs).drop_duplicates("run_dir").set_index("run_dir")
    b = want.set_index("run_dir")
    rows = [r for r in b.index if r in a.index]
    for col in [c for c in b.columns if c in a.columns]:
        source = OVERRIDES if col in overrides else "metrics.json"
        if _kind(a[col].dtype) != _kind(b[col].dtype):
            ledger.fail(name, f"column {shown(col, 40)} holds {_kind(a[col].dtype)}s, the runs' {source} give "
                              f"{_kind(b[col].dtype)}s")
        av, bv = a.loc[rows, col].tolist(), b.loc[rows, col].tolist()
        bad = [i for i, (x, y) in enumerate(zip(av, bv)) if not _equal(x, y)]
        if bad:
            eg = "; ".join(f"{shown(rows[i], 50)}: {shown(repr(_cell(av[i])), 40)}, its {source} "
                           f"{shown(repr(_cell(bv[i])), 40)}" for i in bad[:SHOWN_CELLS])
            ledger.fail(name, f"column {shown(col, 40)}: {len(bad)} of {len(rows)} rows differ from the runs' "
                              f"{source} ({eg})")
    ledger.ok(name, f"every row and column re-derived from the runs' metrics.json and overrides "
                    f"({len(b)} rows x {len(b.columns) + 1} columns)")
