"""The workbench: results across sweeps, in Python, on the command line and in other tools.

A product: it reads what the experiment layer wrote (sweep folders, run folders, tuning
studies), through the report's reader (:mod:`wmr_exp.report.load`, bounded by
:mod:`wmr_exp.untrusted`), and never writes into them.

- :func:`load_sweep` (also ``wmr_exp.load_sweep``): a sweep's metrics table, each run's
  resolved config and lazy time series (:mod:`.sweep`);
- ``wmr-exp runs`` (:mod:`.catalog`), ``wmr-exp compare A B`` (:mod:`.compare`),
  ``wmr-exp export mlflow SWEEP`` (:mod:`.mlflow_export`); the command line is :mod:`.cli`.

Every sweep at once with DuckDB
-------------------------------
Each sweep writes one ``metrics.parquet`` (one row a run; its override keys are columns, so
two sweeps can have different columns). DuckDB reads them all as one table: ``union_by_name``
lines the columns up by name and fills a column a sweep lacks with NULL, ``filename`` adds the
file each row came from. From the folder that holds ``outputs/``:

.. code-block:: python

    import duckdb

    per_controller = duckdb.sql('''
        SELECT regexp_extract(filename, 'sweeps/([^/]+)/metrics.parquet', 1) AS sweep,
               controller, count(*) AS runs, median(iae_pos_post) AS median_iae_pos_post
        FROM read_parquet('outputs/sweeps/*/metrics.parquet', union_by_name = true, filename = true)
        WHERE status = 'ok'
        GROUP BY sweep, controller ORDER BY sweep, controller
    ''').df()

``iae_pos_post`` is in m·s (every metric's unit: SPEC §6.1). ``outputs/**/metrics.parquet``
takes the ad-hoc sweeps (``outputs/multirun/``) and the tuning studies too. DuckDB opens the
files itself: use it on your own results; for folders from elsewhere use :func:`load_sweep`,
whose reads are bounded.
"""


def __getattr__(name):
    if name in ("load_sweep", "Sweep", "Run"):  # loaded on first use: wmr-exp's other commands do without pandas
        from . import sweep

        return getattr(sweep, name)
    raise AttributeError(f"module 'wmr_exp.workbench' has no attribute {name!r}")

#: The DuckDB query of the docstring above (tests/test_workbench.py runs it as written).
DUCKDB_QUERY = __doc__.split(".. code-block:: python")[1].split("''')")[0].split("duckdb.sql('''")[1]

__all__ = ["load_sweep", "Sweep", "Run", "DUCKDB_QUERY"]
