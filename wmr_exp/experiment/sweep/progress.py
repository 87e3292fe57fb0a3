"""Progress of a sweep, from the jobs' own records, whatever the launcher.

Each finished job appends one JSON line to ``<sweep dir>/.progress.jsonl`` (one small
``O_APPEND`` write, atomic on local and network file systems alike for lines this short);
the launching process tails that file in a thread and prints a live line on a terminal,
or one line per run otherwise.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from pathlib import Path

from ...core.status import STATUSES
from ...names import PROGRESS as PROGRESS_FILE


def record(sweep_dir: Path, run: str, status: str, wall: float, reused: bool) -> None:
    """Append one job's outcome (called inside the job, in any process)."""
    line = json.dumps({"run": run, "status": status, "wall": round(wall, 4), "reused": reused}) + "\n"
    fd = os.open(Path(sweep_dir) / PROGRESS_FILE, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line.encode())
    finally:
        os.close(fd)


def _hms(seconds: float) -> str:
    seconds = int(max(0, seconds))
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Tails the progress file and prints done/total, failed, elapsed and ETA."""

    def __init__(self, sweep_dir: Path, total: int, name: str, stream=None, interval: float = 0.5):
        self.path = Path(sweep_dir) / PROGRESS_FILE
        self.total, self.name = total, name
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty()
        self.interval = interval
        self.counts = dict.fromkeys(STATUSES, 0)
        self.reused = 0
        self.done = 0
        self._offset = 0
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self) -> "Progress":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text("")
        self._t0 = time.monotonic()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.poll()
        if self.live:
            self.stream.write("\n")
            self.stream.flush()

    def line(self) -> str:
        elapsed = time.monotonic() - self._t0
        fresh = self.done - self.reused
        left = self.total - self.done
        eta = "--" if fresh == 0 else _hms(elapsed / fresh * left)
        return (f"[{self.name}] {self.done}/{self.total} done, {self.counts['failed']} failed, "
                + (f"{self.counts['lost']} lost, " if self.counts["lost"] else "")
                + f"{self.counts['diverged']} diverged, {self.reused} reused | "
                f"elapsed {_hms(elapsed)}, ETA {eta}")

    def poll(self) -> None:
        try:
            with open(self.path, "rb") as fh:
                fh.seek(self._offset)
                chunk = fh.read()
        except FileNotFoundError:
            return
        end = chunk.rfind(b"\n") + 1
        self._offset += end
        for raw in chunk[:end].splitlines():
            try:
                rec = json.loads(raw)
            except ValueError:
                continue
            self.done += 1
            self.counts[rec["status"]] = self.counts.get(rec["status"], 0) + 1
            self.reused += bool(rec.get("reused"))
            if not self.live:
                tag = "reused" if rec.get("reused") else f"{rec['wall']:.2f} s"
                self.stream.write(f"[{self.name}] [{self.done}/{self.total}] {rec['run']}: {rec['status']} ({tag})\n")
        if self.live:
            self.stream.write("\r\033[K" + self.line())
        self.stream.flush()

    def _loop(self) -> None:
        while not self._stop.wait(self.interval):
            self.poll()
