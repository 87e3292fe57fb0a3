"""Outer (kinematic) and inner (torque) loops, one module each; any outer loop combines with
any inner loop. :mod:`.loop` says what a loop is, :mod:`.registry` where loops are found.

For a loop of your own (README, "Add your own controller")::

    from wmr_exp.core.controllers import InnerIn, inner_loop, num, scalar
"""

from ..fields import choice, num, vector
from ..jit import scalar
from .loop import InnerIn, OuterIn, inner_loop, outer_loop

__all__ = ["InnerIn", "OuterIn", "choice", "inner_loop", "num", "outer_loop", "scalar", "vector"]
