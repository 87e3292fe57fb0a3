"""Outer (kinematic) and inner (torque) loops; any outer loop combines with any inner loop.

The integer codes select a loop inside the compiled engines; ``ideal`` (mu = mu_c) runs the
kinematic engine instead of a torque loop.
"""

from .asmc import ADAPT_DEADZONE, ADAPT_FROZEN, ADAPT_PLAIN
from .outer import OUTER_KANAYAMA, OUTER_PAPER

OUTER_KINDS = {"paper": OUTER_PAPER, "kanayama": OUTER_KANAYAMA}
INNER_KINDS = {"asmc": 0, "smc": 1, "velocity": 2, "ideal": 3}
ADAPTATION_MODES = {"plain": ADAPT_PLAIN, "deadzone": ADAPT_DEADZONE, "frozen": ADAPT_FROZEN}
