"""Running a hostile case in a child process: its exit, its output and its peak memory (VmHWM)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PEAK = ("\nimport sys as _s\n_s.stderr.write('\\nPEAK_KB=' + next(l.split()[1] for l in open('/proc/self/status')"
        " if l.startswith('VmHWM')) + '\\n')\n")


def peak_mb(stderr: str) -> float:
    """The child's peak resident memory (MB) that :func:`run_py` printed."""
    kb = [line.split("=", 1)[1] for line in stderr.splitlines() if line.startswith("PEAK_KB=")]
    return int(kb[-1]) / 1024 if kb else float("nan")


def run_py(code: str, *args, timeout: float = 60, cwd=ROOT, env=None) -> tuple[subprocess.CompletedProcess, float]:
    """Run ``code`` (dedented) in a fresh interpreter; (the completed process, its peak RSS in MB).
    The peak is printed however the code ends (an ``atexit`` hook), so ``sys.exit`` is fine."""
    script = "import atexit as _a\n_a.register(lambda: exec(" + repr(PEAK) + "))\n" + textwrap.dedent(code)
    proc = subprocess.run([sys.executable, "-c", script, *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})
    return proc, peak_mb(proc.stderr)


def run_module(module: str, *args, timeout: float = 60, cwd=ROOT, env=None):
    """``python -m module args`` with its peak RSS: (the completed process, peak MB)."""
    code = (f"import runpy, sys\nsys.argv = [{module!r}, *sys.argv[1:]]\n"
            f"runpy.run_module({module!r}, run_name='__main__', alter_sys=True)\n")
    return run_py(code, *args, timeout=timeout, cwd=cwd, env=env)
