"""Stopping cleanly: SIGTERM as an exception, and worker processes that end with their parent.

A long command (a sweep, ``--verify``) turns SIGTERM into :class:`Interrupted`, a
``KeyboardInterrupt`` like Ctrl-C's, so that ``finally`` blocks run (temporary folders go,
locks are released), launchers such as joblib stop their workers, and the command prints
what finished instead of a traceback. A worker asks Linux to kill it when its parent dies,
even by SIGKILL (``prctl(PR_SET_PDEATHSIG)``), so that no worker is left computing for nobody.
A worker that cannot ask in time (joblib's, which is loky's code until its first job) is ended
by :func:`workers_end_with_me`'s watchdog.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import signal
import subprocess
import sys
import threading

PR_SET_PDEATHSIG = 1
LAUNCHER_PID = "WMR_EXP_LAUNCHER_PID"    # the launching process's id, set by wmr_exp.cli.main for its jobs
LAUNCHER_HOST = "WMR_EXP_LAUNCHER_HOST"  # and the machine it runs on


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


def die_with_launcher() -> None:
    """In a worker process of ``python -m wmr_exp`` (joblib, ...): end with the launcher."""
    import socket

    launcher = os.environ.get(LAUNCHER_PID, "")
    if launcher.isdigit():
        die_with_parent(int(launcher), here=os.environ.get(LAUNCHER_HOST) == socket.gethostname())


# The watchdog: reads its stdin until EOF; "done" before it means this process ended as it
# should. Without it, every process started with KEY=VALUE in its environment is SIGKILLed,
# twice 0.5 s apart (a worker being spawned shows its environment once it has exec'd).
_WATCHDOG = """
import os, signal, sys, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
key, data = sys.argv[1].encode(), b""
while True:
    chunk = os.read(0, 64)
    if not chunk:
        break
    data += chunk
if data.endswith(b"done"):
    sys.exit(0)
for _ in range(2):
    for pid in (int(p) for p in os.listdir("/proc") if p.isdigit() and int(p) != os.getpid()):
        try:
            with open(f"/proc/{pid}/environ", "rb") as fh:
                mine = key in fh.read().split(b"\\0")
            if mine:
                os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    time.sleep(0.5)
"""


@contextlib.contextmanager
def workers_end_with_me(key: str):
    """While the block runs, a watchdog process ends (SIGKILL) every process started with
    ``key``'s value of this process's environment (``NAME``: ``NAME=value``) if this process
    dies without leaving the block, even by SIGKILL (Linux; elsewhere a no-op). For workers that
    cannot ask for the parent-death signal before they could block for ever: a joblib worker
    still being spawned when its launcher is killed was seen blocked for good reading a queue
    whose two ends it holds."""
    if not sys.platform.startswith("linux") or not os.path.isdir("/proc") or key not in os.environ:
        yield
        return
    try:
        dog = subprocess.Popen([sys.executable, "-I", "-c", _WATCHDOG, f"{key}={os.environ[key]}"],
                               stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    except OSError:
        yield
        return
    try:
        yield
    finally:
        with contextlib.suppress(OSError):
            dog.stdin.write(b"done")
            dog.stdin.close()
        with contextlib.suppress(subprocess.TimeoutExpired):
            dog.wait(timeout=5)
