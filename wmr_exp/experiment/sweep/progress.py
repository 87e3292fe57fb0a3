"""Progress of a sweep, from the jobs' own records, whatever the launcher.

Each finished job appends one line to the sweep journal (:mod:`.journal`); the launching
process tails it in a thread and prints a live line on a terminal, or one line per run
otherwise, with the live line itself (done, failed, elapsed, ETA) every ``summary_every``
seconds in which runs finished, for logs (Slurm, nohup, CI). The ETA is the runs left over the
rate at which runs finish here, measured from the first finished run on (so start-up, compiling
and reused runs do not inflate it), for any number of workers and any batching. The journal
is shared by every command running the sweep (two identical sweeps into one folder): a
command counts only the lines written after it started by its own jobs (``by``: the
launching process, which jobs know from ``$WMR_EXP_LAUNCHER_PID``), and each run once.
"""

from __future__ import annotations

import io
import os
import sys
import threading
import time
from pathlib import Path

from ...core.status import STATUSES
from . import journal
from .journal import LAUNCHER_PID, record  # noqa: F401 - the jobs' side, re-exported


def _hms(seconds: float) -> str:
    seconds = int(max(0, seconds))
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Tails the journal and prints done/total, failed, elapsed and ETA."""

    def __init__(self, sweep_dir: Path, total: int, name: str, stream=None, interval: float = 0.5,
                 clock=time.monotonic, summary_every: float = 10.0):
        self.sweep_dir = Path(sweep_dir)
        self._tail = journal.Tail(self.sweep_dir)
        self.total, self.name = total, name
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty()
        self.interval = interval
        self.summary_every = summary_every
        self.counts = dict.fromkeys(STATUSES, 0)
        self.reused = 0
        self.unrecorded = 0
        self.done = 0
        self.clock = clock
        self._t0 = clock()
        self._summary = (self._t0, 0)  # (time, done) of the last summary line written to a log
        self._first = None  # (time, fresh runs done) at the first fresh run
        self._seen: set[str] = set()
        self._me = str(os.getpid())
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self) -> "Progress":
        journal.journal_dir(self.sweep_dir).mkdir(parents=True, exist_ok=True)
        self._tail = journal.Tail(self.sweep_dir, from_now=True)  # this multirun's lines only
        self._t0 = self.clock()
        self._summary = (self._t0, 0)
        self._thread.start()
        return self

    def halt(self) -> None:
        """Stop printing at once (a signal ends the multirun); safe in a signal handler."""
        self._stop.set()
        self.live = False
        self.stream = io.StringIO()  # whatever is left to print goes nowhere

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.poll()
        if self.live:
            self.stream.write("\n")
            self.stream.flush()

    def eta(self) -> float | None:
        """Seconds left, or None before a rate is known."""
        now = self.clock()
        fresh = self.done - self.reused
        left = max(0, self.total - self.done)
        if left == 0:
            return 0.0
        if self._first is None or fresh <= self._first[1]:
            return None if fresh == 0 else (now - self._t0) / fresh * left
        t1, n1 = self._first
        return (now - t1) / (fresh - n1) * left

    def line(self) -> str:
        elapsed = self.clock() - self._t0
        left = self.eta()
        eta = "--" if left is None else _hms(left)
        return (f"[{self.name}] {self.done}/{self.total} done, {self.counts['failed']} failed, "
                + (f"{self.counts['lost']} lost, " if self.counts["lost"] else "")
                + f"{self.counts['diverged']} diverged, {self.reused} reused | "
                f"elapsed {_hms(elapsed)}, ETA {eta}")

    def poll(self) -> None:
        for rec in self._tail():
            run, status = str(rec["run"]), str(rec["status"])
            if rec.get("by") not in (None, "", self._me) or run in self._seen:  # another command's job
                continue
            self._seen.add(run)
            self.done += 1
            self.counts[status] = self.counts.get(status, 0) + 1
            self.reused += bool(rec.get("reused"))
            self.unrecorded += rec.get("recorded") is False
            if not self.live:
                tag = "reused" if rec.get("reused") else f"{rec['wall']:.2f} s"
                self.stream.write(f"[{self.name}] [{self.done}/{self.total}] {rec['run']}: {rec['status']} ({tag})\n")
        if self._first is None and self.done > self.reused:
            self._first = (self.clock(), self.done - self.reused)  # the rate is measured from here
        if self.live:
            self.stream.write("\r\033[K" + self.line())
        elif self.done > self._summary[1] and self.clock() - self._summary[0] >= self.summary_every:
            self.stream.write(self.line() + "\n")
            self._summary = (self.clock(), self.done)
        self.stream.flush()

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            self.poll()
