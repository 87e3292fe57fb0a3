"""Outer (kinematic) and inner (torque) loops; any outer loop combines with any inner loop.

The integer codes select a loop inside the compiled engine.
"""

from .asmc import ADAPT_DEADZONE, ADAPT_FROZEN, ADAPT_PLAIN

OUTER_KINDS = {"paper": 0, "kanayama": 1}
INNER_KINDS = {"asmc": 0, "smc": 1, "velocity": 2, "ideal": 3}
ADAPTATION_MODES = {"plain": ADAPT_PLAIN, "deadzone": ADAPT_DEADZONE, "frozen": ADAPT_FROZEN}
