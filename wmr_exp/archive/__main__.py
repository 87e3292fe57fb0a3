"""Entry point: ``python -m wmr_exp.archive``."""

import sys

from .cli import main

sys.exit(main())
