"""Entry point: ``python -m wmr_exp``."""

import sys

from .cli import main

sys.exit(main())
