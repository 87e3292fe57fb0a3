"""The sweep journal: one JSON line per finished job, what progress and aggregation read.

Each process that runs jobs appends to its own file,
``<sweep dir>/.journal/<host>-<launcher pid>-<pid>.jsonl`` (one ``O_APPEND`` write a line), so
lines from different processes or machines never interleave, on local and network file
systems alike; a command compacts only its own jobs' files (another command may be running
the same sweep). A line holds the job's run folder, status,
wall time, whether it was reused and, for aggregation, the run's metrics record, its overrides
and the modification time of the ``metrics.json`` they came from. Aggregation trusts a line
only while that file is unchanged, and compacts the journal into ``rows.jsonl`` (one line a
run). A line that cannot be parsed (a kill mid-write) is skipped: the run folder is the
record, the journal a shortcut to it.
"""

from __future__ import annotations

import json
import os
import socket
from pathlib import Path
from typing import Iterator

from ...names import JOURNAL
from ..lifecycle import LAUNCHER_PID

COMPACT = "rows.jsonl"
MAX_READ = 64 * 2**20  # bytes of a journal file read a call
MAX_LINE = 2**20  # a longer line is damage (a run's line is a few KB): skipped


def _launcher() -> str:
    return os.environ.get(LAUNCHER_PID, "")


def journal_dir(sweep_dir: Path) -> Path:
    return Path(sweep_dir) / JOURNAL


def _plain(value):
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    raise TypeError(f"not JSON serialisable: {value!r}")


def entry_line(entry: dict) -> bytes:
    return (json.dumps(entry, default=_plain) + "\n").encode()


def record(sweep_dir: Path, run: str, status: str, wall: float, reused: bool, rec: dict | None = None,
           overrides: list[str] | None = None, mtime_ns: int | None = None, recorded: bool = True) -> None:
    """Append one job's outcome (called inside the job, in any process); ``recorded`` False:
    the run's folder could not be written, so the run is in no metrics.json."""
    entry = {"run": run, "status": status, "wall": round(wall, 4), "reused": reused, "by": _launcher()}
    if not recorded:
        entry["recorded"] = False
    if rec is not None:
        entry.update(rec=rec, overrides=list(overrides or []), mtime_ns=mtime_ns)
    folder = journal_dir(sweep_dir)
    path = folder / f"{socket.gethostname()}-{_launcher() or 'x'}-{os.getpid()}.jsonl"
    flags = os.O_WRONLY | os.O_APPEND | os.O_CREAT
    try:
        fd = os.open(path, flags, 0o644)
    except FileNotFoundError:
        folder.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, flags, 0o644)
    try:
        os.write(fd, entry_line(entry))
    finally:
        os.close(fd)


class Tail:
    """Reads the journal's new complete lines, file by file, from where it stopped
    (``from_now``: lines already there are skipped; ``compacted``: ``rows.jsonl`` too, which
    holds no job's outcome but the runs' rows)."""

    def __init__(self, sweep_dir: Path, from_now: bool = False, compacted: bool = False):
        self.folder = journal_dir(sweep_dir)
        self.compacted = compacted
        self._offsets: dict[str, int] = {}
        if from_now:
            for name in self._names():
                try:
                    self._offsets[name] = (self.folder / name).stat().st_size
                except OSError:
                    pass

    def _names(self) -> list[str]:
        try:
            return sorted(e.name for e in os.scandir(self.folder) if e.name.endswith(".jsonl")
                          and (self.compacted or e.name != COMPACT))
        except FileNotFoundError:
            return []

    def __call__(self) -> Iterator[dict]:
        from ...untrusted import Unsafe, open_inside

        for name in self._names():
            offset = self._offsets.get(name, 0)
            try:  # a regular file only (a FIFO here would block), at most MAX_READ bytes a call
                with os.fdopen(open_inside(self.folder, name), "rb") as fh:
                    if os.fstat(fh.fileno()).st_size < offset:
                        offset = 0  # compacted away and begun anew
                    fh.seek(offset)
                    chunk = fh.read(MAX_READ)
            except Unsafe:
                continue
            end = chunk.rfind(b"\n") + 1 or (len(chunk) if len(chunk) == MAX_READ else 0)  # a huge line: skipped
            self._offsets[name] = offset + end
            for raw in chunk[:end].splitlines():
                if len(raw) > MAX_LINE:
                    continue
                try:
                    entry = json.loads(raw)
                except (ValueError, RecursionError):
                    continue
                if isinstance(entry, dict) and "status" in entry and isinstance(entry.get("run"), str):
                    yield entry

    def files(self) -> list[str]:
        return list(self._offsets)


def runs(sweep_dir: Path) -> tuple[dict[str, list[dict]], list[str]]:
    """Every journal line with a metrics record, by run folder (oldest file first), and the
    journal files read."""
    tail = Tail(sweep_dir, compacted=True)
    out: dict[str, list[dict]] = {}
    for e in tail():
        if isinstance(e.get("rec"), dict):
            out.setdefault(e["run"], []).append(e)
    return out, tail.files()


def compact(sweep_dir: Path, entries: list[dict], consumed: list[str]) -> None:
    """Write one line a run (``entries``) to ``rows.jsonl`` and remove the journal files read
    (``consumed``) that this command's jobs wrote (or jobs of no command)."""
    from ..io.run_files import atomic_write_bytes

    folder = journal_dir(sweep_dir)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(folder / COMPACT, b"".join(entry_line(e) for e in entries))  # no temp file left on failure
    mine = {str(os.getpid()), _launcher(), "x"} - {""}
    for name in consumed:
        parts = name[: -len(".jsonl")].rsplit("-", 2)
        if name != COMPACT and len(parts) == 3 and parts[1] in mine:
            (folder / name).unlink(missing_ok=True)
