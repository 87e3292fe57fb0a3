"""Hydra callback: progress while a multirun runs, then metrics.parquet, a summary and the report.

Registered in ``conf/config.yaml`` under ``hydra.callbacks``; it runs in the launching
process for every launcher. The jobs themselves never raise for a failed run (see
:func:`wmr_exp.cli.task`), so Hydra always reaches ``on_multirun_end``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from .experiment.sweep.collect import collect, summary_line
from .experiment.sweep.progress import Progress
from .names import REPORT_HTML, REPORT_PDF, SUMMARY

STATE: dict = {}


def sweep_settings(config, sweep_dir: Path) -> tuple[str, bool]:
    """The sweep's name (its sweep file's, else the folder's) and whether to render a report."""
    node = config.get("sweep") or {}
    return str(node.get("name") or sweep_dir.name), bool(node.get("report", True))


def _report_is_fresh(sweep_dir: Path) -> bool:
    summary = sweep_dir / SUMMARY
    outs = [sweep_dir / REPORT_HTML, sweep_dir / REPORT_PDF]
    return all(p.is_file() and p.stat().st_mtime_ns >= summary.stat().st_mtime_ns for p in outs)


def finish(sweep_dir: Path, name: str, report: bool, reused: int | None = None) -> int:
    """Aggregate, print the summary, render the report. Returns the exit status.

    ``reused`` given means nothing ran: the report is then rendered only when it is older
    than metrics.parquet (``python -m wmr_exp.report DIR`` re-renders on demand)."""
    progress = STATE.pop("progress", None)
    if progress is not None:
        progress.stop()
    df = collect(sweep_dir)
    n_ok = int((df["status"] != "failed").sum())
    nothing_ran = reused is not None
    if reused is None:
        reused = progress.reused if progress is not None else 0
    print(f"wmr_exp: {summary_line(df, name)}; {reused} reused -> {sweep_dir / SUMMARY}", flush=True)
    if nothing_ran and report and _report_is_fresh(sweep_dir):
        print(f"wmr_exp: report up to date -> {sweep_dir / REPORT_HTML}", flush=True)
        report = False
    if report and len(df):
        try:
            from .report import render_report

            out = render_report(sweep_dir)
            print(f"wmr_exp: report -> {out['html']} and {out['pdf']}", flush=True)
        except ImportError:
            pass
        except Exception as exc:  # noqa: BLE001 - the runs are safe on disk; say what failed
            print(f"wmr_exp: report failed: {type(exc).__name__}: {exc} "
                  f"(re-render with: python -m wmr_exp.report {sweep_dir})", file=sys.stderr)
    STATE.clear()
    return 0 if (n_ok or not len(df)) else 1


class SweepCallback(Callback):
    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        from .experiment.sweep.plan import expand, sweep_params

        sweep_dir = Path(config.hydra.sweep.dir)
        jobs = expand(sweep_params(config), list(config.hydra.overrides.task))
        name, report = sweep_settings(config, sweep_dir)
        STATE.update(sweep_dir=sweep_dir, name=name, report=report)
        STATE["progress"] = Progress(sweep_dir, len(jobs), name).start()

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        if "sweep_dir" in STATE:
            try:
                code = finish(STATE["sweep_dir"], STATE["name"], STATE["report"])
            except Exception as exc:  # noqa: BLE001 - Hydra would turn it into a warning
                print(f"wmr_exp: aggregating {STATE.get('sweep_dir')} failed: {type(exc).__name__}: {exc} "
                      f"(the runs are on disk; retry with python -m wmr_exp.experiment.sweep.collect DIR)", file=sys.stderr)
                sys.exit(1)
            if code:
                print("wmr_exp: every run failed", file=sys.stderr)
                sys.exit(code)
