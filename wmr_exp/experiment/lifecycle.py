"""Stopping cleanly: SIGTERM as an exception, and worker processes that end with their parent.

A long command (a sweep, ``--verify``) turns SIGTERM into :class:`Interrupted`, a
``KeyboardInterrupt`` like Ctrl-C's, so that ``finally`` blocks run (temporary folders go,
locks are released), launchers such as joblib stop their workers, and the command prints
what finished instead of a traceback. A worker asks Linux to kill it when its parent dies,
even by SIGKILL (``prctl(PR_SET_PDEATHSIG)``), so that no worker is left computing for nobody.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import sys
import threading

PR_SET_PDEATHSIG = 1


class Interrupted(KeyboardInterrupt):
    """A termination signal, raised in the main thread like Ctrl-C's KeyboardInterrupt."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def signal_number(exc: BaseException) -> int:
    """The signal behind an interrupt: SIGTERM for :class:`Interrupted`, else SIGINT (Ctrl-C)."""
    return getattr(exc, "signum", signal.SIGINT)


def _raise_interrupted(signum, frame):
    raise Interrupted(signum)


@contextlib.contextmanager
def sigterm_raises():
    """While the block runs, SIGTERM raises :class:`Interrupted` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGTERM, _raise_interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


@contextlib.contextmanager
def signals_ignored():
    """Let a cleanup (removing a temporary folder, printing the summary) finish: SIGINT and
    SIGTERM are ignored while the block runs (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


def running(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine and has not ended (a zombie has)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read()
    except OSError:
        return False
    return stat[stat.rindex(b")") + 2:][:1] not in (b"Z", b"X")


def die_with_parent(parent: int | None = None, here: bool = False) -> None:
    """Have this process killed (SIGKILL) when its parent dies (Linux; elsewhere a no-op).

    With ``parent`` given, only when that process is this one's parent (a worker of the
    launching command, not the command itself). Usable as a process pool's ``initializer``.
    With ``here`` too (``parent`` runs on this machine), a process whose ``parent`` has already
    ended is killed now: a worker orphaned before it could ask (joblib's workers ask at their
    first job, which can come after the launching command was killed)."""
    if not sys.platform.startswith("linux"):
        return
    if parent is not None and (os.getppid() != parent or os.getpid() == parent):
        if here and os.getpid() != parent and not running(parent):
            os.kill(os.getpid(), signal.SIGKILL)
        return
    expected = os.getppid()
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != expected:  # the parent died before the request took effect
        os.kill(os.getpid(), signal.SIGKILL)
