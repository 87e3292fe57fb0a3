"""Hydra callback: progress while a multirun runs, then metrics.parquet, a summary and the report.

Registered in ``conf/config.yaml`` under ``hydra.callbacks``; it runs in the launching
process for every launcher. The jobs themselves never raise for a failed run (see
:func:`wmr_exp.experiment.job.run_job`), so Hydra always reaches ``on_multirun_end``.
What it tracks between the two calls lives on the callback object Hydra made for this multirun.
"""

from __future__ import annotations

import os
import signal
import sys
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from .experiment.sweep.collect import collect, summary_line
from .experiment.sweep.progress import Progress
from .experiment.tune.attach import attach_tuning
from .names import REPORT_HTML, REPORT_PDF, SUMMARY


NOT_WRITTEN = 3  # finish's exit status when the runs ended but metrics.parquet cannot be written


def sweep_settings(config, sweep_dir: Path) -> tuple[str, bool]:
    """The sweep's name (its sweep file's, else the folder's) and whether to render a report."""
    node = config.get("sweep") or {}
    return str(node.get("name") or sweep_dir.name), bool(node.get("report", True))


def _report_is_fresh(sweep_dir: Path) -> bool:
    summary = sweep_dir / SUMMARY
    outs = [sweep_dir / REPORT_HTML, sweep_dir / REPORT_PDF]
    return all(p.is_file() and p.stat().st_mtime_ns >= summary.stat().st_mtime_ns for p in outs)


def finish(sweep_dir: Path, name: str, report: bool, reused: int | None = None,
           progress: Progress | None = None) -> int:
    """Stop ``progress``, aggregate, print the summary, render the report. Returns the exit status.

    ``reused`` given means nothing ran: the report is then rendered only when it is older
    than metrics.parquet (``python -m wmr_exp.report DIR`` re-renders on demand). Exit status:
    0, 1 when every run failed, :data:`NOT_WRITTEN` when metrics.parquet cannot be written."""
    if progress is not None:
        progress.stop()
    lost = progress.unrecorded if progress is not None else 0
    unwritten = f"; {lost} could not be recorded (their folders cannot be written, see above)" if lost else ""
    try:
        df = collect(sweep_dir)
    except OSError as exc:  # a full disk: the summary still, from what the runs wrote
        df = collect(sweep_dir, write=False)
        print(f"wmr_exp: {summary_line(df, name)}{unwritten}; {SUMMARY} cannot be written ({exc.strerror or exc}), "
              f"no file is left half-written; retry with python -m wmr_exp.experiment.sweep.collect {sweep_dir}",
              file=sys.stderr, flush=True)
        return NOT_WRITTEN
    attach_tuning(sweep_dir, df)
    n_ok = int((df["status"] != "failed").sum())
    nothing_ran = reused is not None
    if reused is None:
        reused = progress.reused if progress is not None else 0
    print(f"wmr_exp: {summary_line(df, name)}; {reused} reused{unwritten} -> {sweep_dir / SUMMARY}", flush=True)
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
    return 0 if (n_ok or not len(df)) else 1


def write_tuned(config: DictConfig, study_dir: Path) -> int:
    """After a tuning study: the tuned preset and its record (wmr_exp.experiment.tune.preset)."""
    from omegaconf import OmegaConf

    from .experiment.tune.preset import write_preset

    cfg = {k: OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
           for k, v in config.items() if k != "hydra"}
    searchpath = [str(o) for o in config.hydra.overrides.hydra if str(o).startswith("hydra.searchpath=")]
    path = write_preset(study_dir, cfg, list(config.hydra.overrides.task), searchpath=searchpath)
    print(f"wmr_exp: tuned preset -> {path} (controller=tuned/{path.stem})", flush=True)
    return 0


class SweepCallback(Callback):
    """Progress from the first job on; metrics.parquet, the summary and the report at the end."""

    def __init__(self) -> None:
        self.sweep: tuple[Path, str, bool] | None = None  # folder, name, report?
        self.progress: Progress | None = None
        self.tune = False  # a tuning study: the tuned preset is written at the end

    def __getstate__(self) -> dict:
        # launchers pickle Hydra's context, callbacks included, for their workers: the
        # progress line (a thread) stays in the launching process
        return {"sweep": self.sweep, "progress": None, "_handlers": {}, "tune": self.tune}

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        from .experiment.compose import conf_composer
        from .experiment.resolvers import as_lines
        from .experiment.sweep.plan import axes, sweep_params

        sweep_dir = Path(config.hydra.sweep.dir)
        self.tune = bool(config.get("tune"))
        if self.tune:  # a tuning study: Optuna's trials, each a job
            total = int(config.tune.n_trials)
        else:
            total = 1
            for a in axes(sweep_params(config), as_lines(config.hydra.overrides.task), conf_composer().parse):
                total *= len(a)
        name, report = sweep_settings(config, sweep_dir)
        self.sweep = (sweep_dir, name, report)
        self.progress = Progress(sweep_dir, total, name).start()
        self._quiet_on_signals()

    def _quiet_on_signals(self) -> None:
        """On SIGINT/SIGTERM, stop the progress line before the handler in place runs (which
        ends the multirun; the CLI then prints what finished); restored at the end."""
        progress, self._handlers = self.progress, {}

        def handler(signum, frame):
            progress.halt()
            previous = self._handlers.get(signum, signal.SIG_DFL)
            if callable(previous):
                previous(signum, frame)
            elif previous == signal.SIG_DFL:
                signal.signal(signum, signal.SIG_DFL)
                os.kill(os.getpid(), signum)

        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                previous = signal.getsignal(sig)
                if previous != signal.SIG_IGN:
                    self._handlers[sig] = previous
                    signal.signal(sig, handler)
            except ValueError:  # not the main thread: nothing to wrap
                pass

    def _restore_signals(self) -> None:
        for sig, previous in getattr(self, "_handlers", {}).items():
            try:
                signal.signal(sig, previous if previous is not None else signal.SIG_DFL)
            except ValueError:
                pass
        self._handlers = {}

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        self._restore_signals()
        if self.sweep is not None:
            sweep_dir, name, report = self.sweep
            progress, self.sweep, self.progress = self.progress, None, None
            try:
                code = finish(sweep_dir, name, report, progress=progress)
                if self.tune:
                    code = code or write_tuned(config, sweep_dir)
            except Exception as exc:  # noqa: BLE001 - Hydra would turn it into a warning
                print(f"wmr_exp: aggregating {sweep_dir} failed: {type(exc).__name__}: {exc} "
                      f"(the runs are on disk; retry with python -m wmr_exp.experiment.sweep.collect DIR)", file=sys.stderr)
                sys.exit(1)
            if code:
                if code != NOT_WRITTEN:
                    print("wmr_exp: every run failed", file=sys.stderr)
                sys.exit(code)
