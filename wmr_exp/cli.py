"""``python -m wmr_exp [overrides]``: one run, or a multirun (``-m`` or ``+sweep=NAME``).

Every job's config is validated before Hydra starts, so a user's mistake stops the
command at once with one line naming the key, the value and what is allowed (exit 2).
A job never raises: whatever goes wrong inside it (a failing simulation, a full disk, a
folder that cannot be written, an interpolation that cannot be resolved) becomes that run's
``failed`` record, or one line when not even that can be written, and the sweep goes on.
SIGTERM and Ctrl-C stop the sweep and its workers and print the summary of what finished.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import sys
from pathlib import Path

import hydra
from hydra.types import RunMode
from omegaconf import OmegaConf

from .callback import finish, sweep_settings
from .experiment.compose import CONF_DIR, conf_composer
from .experiment.config import ConfigError
from .experiment.identity import run_id
from .experiment.io.run_files import finished_record, temp_path
from .experiment.job import Task, one_line
from .experiment.lifecycle import LAUNCHER_HOST, LAUNCHER_PID, sigterm_raises, signal_number, workers_end_with_me
from .experiment.sweep.plan import (NAME_MAX, check_job_folders, check_jobs, check_run_folder, job_config_overrides,
                                    plan_jobs, validation_jobs)
from .names import METRICS, SUMMARY

HYDRA_INFO_FLAGS = ("--help", "-h", "--hydra-help", "--cfg", "-c", "--info", "-i", "--version",
                    "--shell-completion", "-sc", "--resolve", "-p", "--package")


# Hydra's command-line flags that take the next word as their value
FLAGS_WITH_VALUE = ("--config-path", "-cp", "--config-name", "-cn", "--config-dir", "-cd", "--experimental-rerun",
                    "--package", "-p", "--info", "-i", "--shell-completion", "-sc")


def _overrides(argv: list[str]) -> list[str]:
    return [a for a in argv if not a.startswith("-") and ("=" in a or a.startswith("~"))]


def check_words(argv: list[str]) -> None:
    """Every word of the command is a flag, a flag's value or an override: ConfigError for a
    word Hydra would take for an override without ``=`` (``plant.m`` alone)."""
    after_flag = False
    for a in argv:
        if a.startswith("-"):
            after_flag = a in FLAGS_WITH_VALUE
            continue
        if not after_flag and "=" not in a and not a.startswith("~"):
            raise ConfigError(a, None, "an override needs a value: key=value (or ~key to delete it)")
        after_flag = False


LAUNCHER_COUNTS = {"n_jobs": "-1 (one a CPU) or a whole number >= 1", "n_workers": "a whole number >= 1"}


def check_launcher(hcfg) -> None:
    """The launcher's worker counts and batch size, before it starts (hydra.launcher.*)."""
    node = OmegaConf.to_container(hcfg.hydra.launcher, resolve=True) if hcfg.hydra.get("launcher") else {}
    for key, allowed in LAUNCHER_COUNTS.items():
        value = node.get(key)
        if key in node and value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                                  or value == 0 or value < -1 or (key == "n_workers" and value < 1)):
            raise ConfigError(f"hydra.launcher.{key}", value, f"must be {allowed}")
    size = node.get("batch_size", "auto")
    if size not in (None, "auto") and (isinstance(size, bool) or not isinstance(size, int) or size < 1):
        raise ConfigError("hydra.launcher.batch_size", size, "must be auto or a whole number >= 1")


def _is_multirun(argv: list[str], hcfg) -> bool:
    return "-m" in argv or "--multirun" in argv or hcfg.hydra.mode == RunMode.MULTIRUN


def prevalidate(argv: list[str]) -> tuple[int, tuple | None]:
    """Validate every job of this command and compile (or load) the engine of each pair of
    loops it uses, so the workers load it from the disk cache and a loop Numba cannot compile
    stops here; print the first error and return (2, None), else (0, (jobs, composed hydra
    config)). In a multirun, a job whose interpolation cannot be resolved here is left to run
    (it may resolve where the job runs; if not, that run is recorded as failed); a single run
    must resolve."""
    overrides = _overrides(argv)
    composer = conf_composer()
    try:
        check_words(argv)
        all_jobs, hcfg = plan_jobs(overrides, composer)
        multirun = _is_multirun(argv, hcfg)
        if multirun:
            check_launcher(hcfg)
            check_job_folders(all_jobs, hcfg, composer.parse)
        else:
            all_jobs = [overrides]  # a single run's overrides as given (a sweeper's grid rewrites ~key as ~key=)
            _check_run_dir(hcfg)
        check_jobs(validation_jobs(all_jobs), composer, tolerate_interpolation=multirun, compile_loops=True)
    except ConfigError as exc:
        print(f"wmr_exp: {exc}", file=sys.stderr)
        return 2, None
    return 0, (all_jobs, hcfg)


def _check_run_dir(hcfg) -> None:
    """A single run's ``hydra.run.dir`` must not be a file (a folder only Hydra can resolve is
    left to Hydra)."""
    try:
        run_dir = Path(str(hcfg.hydra.run.dir))
    except Exception:  # noqa: BLE001
        return
    longest = max(run_dir.parts, key=lambda part: len(part.encode()), default="")
    if len(longest.encode()) > NAME_MAX:
        raise ConfigError("hydra.run.dir", str(run_dir), f"a folder name of {len(longest.encode())} bytes, more than a "
                                                         f"file system allows ({NAME_MAX}): shorten it (controller.name?)")
    check_run_folder(run_dir, "hydra.run.dir", str(run_dir))


def reuse_finished_sweep(jobs: list[list[str]], hcfg) -> int | None:
    """When every job of a multirun already finished with the same identity, skip Hydra's
    launch (which composes each job twice) and only aggregate; return the exit status.
    Return None when something is left to run."""
    sweep_dir = Path(str(hcfg.hydra.sweep.dir))
    if hcfg.get("cache", {}).get("force", False) or not (sweep_dir / SUMMARY).is_file():
        return None
    records = (finished_record(p.parent) for p in sweep_dir.rglob(METRICS))
    done = {rec.get("run_id") for rec in records if rec}
    if len(done) < len(jobs):
        return None
    composer = conf_composer()
    try:
        if any(run_id(composer.plain(job_config_overrides(job))) not in done for job in jobs):
            return None
    except ConfigError:  # e.g. an interpolation only a job resolves: let the jobs decide
        return None
    name, report = sweep_settings(hcfg, sweep_dir)
    print(f"[{name}] all {len(jobs)} runs finished earlier with the same config and code: reused "
          f"(cache.force=true redoes them)", file=sys.stderr)
    return finish(sweep_dir, name, report, reused=len(jobs))


def cannot_write(folder: Path) -> str:
    """Why nothing can be written in ``folder`` (made if missing), or "" when a file can be."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = temp_path(folder / ".write-probe")  # unique: two commands may probe at once
        with open(probe, "xb") as fh:
            fh.write(b"wmr_exp\n")
        probe.unlink()
        return ""
    except OSError as exc:
        return f"{type(exc).__name__}: {one_line(exc, 160)}"


def tune_all(argv: list[str]) -> int:
    """``+tune=all``: one study per controller, one after the other, the same protocol."""
    from .experiment.tune.study import for_each, tune_names

    codes = {}
    for name in tune_names():
        print(f"wmr_exp: tuning {name}", file=sys.stderr, flush=True)
        codes[name] = main(for_each(argv, name))
        if codes[name] == 2:
            return 2
    failed = [n for n, c in codes.items() if c]
    print(f"wmr_exp: tuned {len(codes) - len(failed)} of {len(codes)} controllers"
          + (f"; failed: {', '.join(failed)}" if failed else ""), file=sys.stderr)
    return 1 if failed else 0


def prevalidate_tune(argv: list[str]) -> list[str] | None:
    """The study's command line (``+tune=NAME`` expanded), checked; None after printing the
    first mistake."""
    from .experiment.tune.study import study_argv, validate_study

    try:
        argv = study_argv(argv)
        validate_study(_overrides(argv))
    except ConfigError as exc:
        print(f"wmr_exp: {exc}", file=sys.stderr)
        return None
    return argv


task = hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")(Task())


def _interrupted(exc: KeyboardInterrupt, hcfg, multirun: bool) -> int:
    """The line that ends an interrupted command: what finished and where; 128 + the signal."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # a second signal ends at once, without a traceback
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signum = signal_number(exc)
    what = signal.Signals(signum).name
    if not multirun or hcfg is None:
        print(f"wmr_exp: interrupted ({what}); nothing of this run was kept", file=sys.stderr, flush=True)
        return 128 + signum
    from .experiment.sweep.collect import collect, summary_line

    sweep_dir = Path(str(hcfg.hydra.sweep.dir))
    name, _ = sweep_settings(hcfg, sweep_dir)
    try:
        df = collect(sweep_dir)
        done = f"{summary_line(df, name)} finished -> {sweep_dir / SUMMARY}"
    except Exception as err:  # noqa: BLE001 - nothing finished yet, or the folder cannot be written
        done = f"no summary ({type(err).__name__}: {one_line(err, 120)})"
    print(f"wmr_exp: interrupted ({what}): {done}; re-run the same command to resume", flush=True)
    return 128 + signum


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    checked = not any(a.split("=")[0] in HYDRA_INFO_FLAGS for a in argv)
    from .experiment.tune.study import ALL, study_argv, tune_choice

    tune = tune_choice(argv)
    if tune == ALL:
        return tune_all(argv)
    if tune:
        argv = prevalidate_tune(argv) if checked else study_argv(argv)
        if argv is None:
            return 2
        checked = False  # a study's jobs are Optuna's trials: validate_study has checked them
    hcfg, multirun = None, "-m" in argv or "--multirun" in argv
    try:
        with sigterm_raises():
            if checked:
                code, plan = prevalidate(argv)
                if code:
                    return code
                jobs, hcfg = plan
                multirun = _is_multirun(argv, hcfg)
                try:
                    target = Path(str(hcfg.hydra.sweep.dir)) if multirun else Path(str(hcfg.hydra.run.dir)).parent
                except Exception:  # noqa: BLE001 - a folder only Hydra can resolve: Hydra will say
                    target = None
                why = cannot_write(target) if target is not None else ""
                if why:  # nothing can be written at all: one line, nothing started
                    print(f"wmr_exp: cannot write in {target} ({why}): nothing was run", file=sys.stderr)
                    return 1
                if multirun:
                    code = reuse_finished_sweep(jobs, hcfg)
                    if code is not None:
                        return code
            sys.argv = [sys.argv[0], *argv]
            os.environ[LAUNCHER_PID], os.environ[LAUNCHER_HOST] = str(os.getpid()), socket.gethostname()
            try:
                with workers_end_with_me(LAUNCHER_PID) if multirun else contextlib.nullcontext():
                    task()
            except ValueError as exc:
                if not str(exc).startswith("Only one of"):  # Hydra's check of its command-line flags
                    raise
                print(f"wmr_exp: {exc}", file=sys.stderr)
                return 2
    except KeyboardInterrupt as exc:
        return _interrupted(exc, hcfg, multirun)
    return 0
