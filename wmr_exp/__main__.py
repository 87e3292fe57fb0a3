"""Entry point: ``python -m wmr_exp``."""

import glob
import logging
import os
import sys

from .cli import main


def _has_children() -> bool:
    """Whether a process this one started is still alive (Linux; True where it cannot tell)."""
    try:
        return any(open(f).read().split() for f in glob.glob(f"/proc/{os.getpid()}/task/*/children"))
    except OSError:
        return True


code = main()
# Everything a command writes has been written and renamed into place by now. With no child
# process left, skip the interpreter's teardown of the numerical stack (~0.3 s at every exit).
if isinstance(code, int) and not _has_children() and glob.glob(f"/proc/{os.getpid()}/task/*/children"):
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
sys.exit(code)
