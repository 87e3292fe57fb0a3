"""Entry point: ``python -m wmr_exp`` and the ``wmr-exp`` command."""

import gc
import glob
import logging
import os
import sys
from pathlib import Path

from .cli import main
from .workbench.cli import COMMANDS


def _no_child_left() -> bool:
    """Whether no process this one started is alive (Linux's /proc; False where it cannot tell)."""
    files = glob.glob(f"/proc/{os.getpid()}/task/*/children")
    try:
        return bool(files) and not any(Path(f).read_text().split() for f in files)
    except OSError:
        return False


def run() -> None:
    """Run the command line and exit with its code."""
    # The imported stack (~150,000 tracked objects) lives as long as the process: keep it out of
    # the collector's full passes (one in the up-front check of the default sweep: 0.10-0.15 s,
    # with this 0.01-0.02 s).
    gc.freeze()
    argv = sys.argv[1:]
    if argv and argv[0] in COMMANDS:  # wmr-exp runs / compare / export: the workbench, not Hydra
        from .workbench.cli import main as workbench

        code = workbench(argv)
    else:
        code = main()
    # Everything a command writes has been written and renamed into place by now. With no child
    # process left, skip the interpreter's teardown of the numerical stack (~0.3 s at every exit).
    if isinstance(code, int) and _no_child_left():
        logging.shutdown()
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    run()
