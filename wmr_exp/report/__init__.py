"""The sweep report: ``render_report(sweep_dir)`` -> ``report.html`` and ``report.pdf``.

``python -m wmr_exp.report DIR`` does the same from the shell. The report reads only what
the sweep wrote: ``metrics.parquet`` (every table and statistic), the series of a bounded
number of representative runs (the per-run figures: one seed per controller and scenario),
the runs' configs and provenance. Modules: :mod:`.load` (reading), :mod:`.stats`
(statistics), :mod:`.figures` and :mod:`.paper_figs` (matplotlib), :mod:`.render`
(templates in ``report_templates/``, WeasyPrint for the PDF).
"""

from __future__ import annotations

from pathlib import Path

from .errors import ReportInputError

__all__ = ["render_report", "ReportInputError"]


def render_report(sweep_dir, out_dir=None, pdf: bool = True, reference: str | None = None,
                  claims: str | None = None) -> dict:
    """Render the report of the sweep in ``sweep_dir``.

    Parameters
    ----------
    sweep_dir : path
        The sweep folder (holds ``metrics.parquet`` and the run folders).
    out_dir : path, optional
        Where to write; the sweep folder by default.
    pdf : bool
        Also write the PDF (default).
    reference, claims : str, optional
        ``report.reference`` and ``report.claims`` (auto, on, off), instead of the values the
        sweep recorded (:mod:`.settings`).

    Returns
    -------
    dict
        ``html`` and ``pdf``: the paths written (``pdf`` None when not asked for);
        ``problems``: the run files that could not be read (each ``{run_dir, file, reason}``).

    Raises
    ------
    ReportInputError
        The sweep folder or its ``metrics.parquet`` is missing, empty or corrupt, or a report
        setting is not allowed; ``str(exc)`` is one line naming the file or the key.
    """
    import time

    from .load import load_sweep

    t0 = time.perf_counter()
    sweep = load_sweep(Path(sweep_dir), reference, claims)  # bad input fails fast, before matplotlib loads
    from .render import render

    return render(sweep, out_dir, pdf=pdf, started=t0)
