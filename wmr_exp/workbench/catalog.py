"""Every sweep and tuning study under a results folder (``wmr-exp runs``).

A *sweep* is a folder that holds ``metrics.parquet`` (read by :func:`.sweep.load_sweep`); a
*tuning study* one that holds Optuna's journal ``study.log`` or ``trial_*/trial.json`` records
(read bounded, each trial's training runs counted by status). The walk does not follow symbolic
links, skips hidden folders, stops at :data:`MAX_DEPTH` levels and :data:`MAX_FOLDERS` folders,
and does not descend into a sweep or a study (their run folders are not listed one by one).
"""

from __future__ import annotations

import fnmatch
import os
import re
from dataclasses import asdict, dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from ..names import PROVENANCE, SUMMARY, TRIAL
from ..report.errors import ReportInputError
from ..untrusted import MiB, Unsafe, load_json_bounded, read_inside, read_run_json
from .sweep import load_sweep

MAX_DEPTH = 4          # outputs/sweeps/NAME, outputs/multirun/NAME, outputs/tune/NAME: 2
MAX_FOLDERS = 20_000   # folders the walk looks at
MAX_TRIALS = 10_000    # trial records read of one study
COMMIT_RUNS = 20       # runs whose provenance gives a sweep's commit (spread over it)
STUDY_LOG = "study.log"
_TRIAL_DIR = re.compile(r"^trial_\d+$")


@dataclass
class Entry:
    """One sweep or study: what ``wmr-exp runs`` shows of it."""

    kind: str                     # "sweep" or "study"
    path: str                     # relative to the folder searched
    name: str
    date: datetime
    status: dict[str, int] = field(default_factory=dict)   # runs by status
    controllers: list[str] = field(default_factory=list)
    scenarios: list[str] = field(default_factory=list)
    commit: str = "unknown"
    problem: str = ""             # why it could not be read (then only path, kind and date are known)

    @property
    def runs(self) -> int:
        return sum(self.status.values())

    def as_dict(self) -> dict:
        return {**asdict(self), "date": self.date.isoformat(timespec="seconds"), "runs": self.runs}


def _mtime(path: Path) -> datetime:
    try:
        return datetime.fromtimestamp(os.lstat(path).st_mtime, tz=timezone.utc)
    except OSError:
        return datetime.fromtimestamp(0, tz=timezone.utc)


def _is_study(folder: Path, names: list[str]) -> bool:
    return STUDY_LOG in names or any(_TRIAL_DIR.match(n) and os.path.isfile(folder / n / TRIAL) for n in names[:50])


def find(root: Path) -> list[tuple[str, Path]]:
    """``(kind, folder)`` of every sweep and study below ``root`` (``root`` itself included), sorted."""
    root, found, seen = Path(root), [], 0
    for folder, dirs, files in os.walk(root):  # links to folders are not followed
        seen += 1
        depth = len(Path(folder).relative_to(root).parts)
        if seen > MAX_FOLDERS:
            break
        names = sorted(files) + sorted(dirs)
        if _is_study(Path(folder), names):
            found.append(("study", Path(folder)))
            dirs[:] = []
        elif SUMMARY in files:
            found.append(("sweep", Path(folder)))
            dirs[:] = []
        else:
            dirs[:] = sorted(d for d in dirs if not d.startswith(".")) if depth < MAX_DEPTH else []
    return sorted(found, key=lambda kf: str(kf[1]))


def sweep_entry(root: Path, folder: Path) -> Entry:
    """A sweep's :class:`Entry` (its problem in one line if it cannot be read)."""
    rel = str(folder.relative_to(root)) if folder != root else "."
    try:
        s = load_sweep(folder)
    except ReportInputError as exc:
        return Entry("sweep", rel, folder.name, _mtime(folder / SUMMARY), problem=str(exc))
    return Entry("sweep", rel, s.name, s.date, s.status_counts, list(s.controllers), list(s.scenarios),
                 s.commit(COMMIT_RUNS))


def study_entry(root: Path, folder: Path) -> Entry:
    """A tuning study's :class:`Entry`: its trials' training runs by status, its controller, the
    training scenarios and the commit of its first run."""
    rel = str(folder.relative_to(root)) if folder != root else "."
    trials = sorted((p for p in os.listdir(folder) if _TRIAL_DIR.match(p)), key=lambda p: int(p[6:]))[:MAX_TRIALS]
    status: dict[str, int] = {}
    controllers, scenarios, first_run, problems = [], [], None, []
    date = _mtime(folder / STUDY_LOG)
    for t in trials:
        try:
            rec = load_json_bounded(read_inside(folder, f"{t}/{TRIAL}", MiB), f"{t}/{TRIAL}")
        except Unsafe as exc:
            problems.append(str(exc))
            continue
        date = max(date, _mtime(folder / t / TRIAL))
        if not isinstance(rec, dict):
            continue
        if rec.get("controller") and str(rec["controller"]) not in controllers:
            controllers.append(str(rec["controller"]))
        for run in rec.get("runs") or []:
            if not isinstance(run, dict):
                continue
            st = str(run.get("status"))
            status[st] = status.get(st, 0) + 1
            scenario = re.sub(r",seed=\d+$", "", str(run.get("run")))
            if scenario not in scenarios:
                scenarios.append(scenario)
            first_run = first_run or f"{t}/{run.get('run')}"
    commit = "unknown"
    if first_run:
        try:
            commit = str(read_run_json(folder, first_run, PROVENANCE).get("git_commit") or "unknown")
        except (Unsafe, AttributeError):
            pass
    problem = "" if status or not problems else problems[0]
    return Entry("study", rel, folder.name, date, dict(sorted(status.items())), controllers, scenarios, commit,
                 problem=problem or ("" if trials else "no trial records"))


def catalog(root, name=None, controller=None, scenario=None, kind=None, status=None, since=None) -> list[Entry]:
    """Every sweep and study below ``root`` that passes the filters, newest first.

    Parameters
    ----------
    root : path-like
        The folder to search, e.g. ``outputs``.
    name : str, optional
        A shell pattern (``fnmatch``) its name or path must match, e.g. ``"dist*"``.
    controller, scenario : str, optional
        A controller (scenario) label it must have; a shell pattern too.
    kind : {"sweep", "study"}, optional
    status : str, optional
        It must have at least one run of this status (e.g. ``failed``).
    since : datetime or str, optional
        Last written at or after this time (ISO 8601, e.g. ``2026-12-01``; UTC when no zone).
    """
    root = Path(root)
    if isinstance(since, str):
        since = datetime.fromisoformat(since)
    if since is not None and since.tzinfo is None:
        since = since.replace(tzinfo=timezone.utc)
    out = []
    for k, folder in find(root):
        if kind and k != kind:
            continue
        e = sweep_entry(root, folder) if k == "sweep" else study_entry(root, folder)
        if name and not (fnmatch.fnmatch(e.name, name) or fnmatch.fnmatch(e.path, name)):
            continue
        if controller and not fnmatch.filter(e.controllers, controller):
            continue
        if scenario and not fnmatch.filter(e.scenarios, scenario):
            continue
        if status and not e.status.get(status):
            continue
        if since is not None and e.date < since:
            continue
        out.append(e)
    return sorted(out, key=lambda e: (e.date, e.path), reverse=True)


def _short(items: list[str], width: int = 40) -> str:
    text = ", ".join(items)
    return text if len(text) <= width else text[: width - 1] + "…"


def table(entries: list[Entry]) -> str:
    """The entries as a plain-text table, one line each."""
    head = ("kind", "name", "date (UTC)", "runs", "by status", "controllers", "scenarios", "commit", "path")
    rows = [head]
    for e in entries:
        rows.append((e.kind, e.name, e.date.strftime("%Y-%m-%d %H:%M"), str(e.runs),
                     " ".join(f"{k}={v}" for k, v in e.status.items()) or "-",
                     _short(e.controllers), _short(e.scenarios), e.commit[:10],
                     e.path + (f"  ({e.problem})" if e.problem else "")))
    widths = [max(len(r[i]) for r in rows) for i in range(len(head) - 1)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[-1] for r in rows)
