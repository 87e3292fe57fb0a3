"""The ideal inner loop mu = mu_c exactly: the kinematic model (4) alone, for outer-loop
studies (SPEC §4): inner loop ``ideal``. It has no step: it selects the kinematic engine."""

from dataclasses import dataclass

from .loop import Loop
from .registry import register


@dataclass
class IdealInner:
    """mu = mu_c exactly: the kinematic model alone (no parameters)."""


register(Loop("inner", "ideal", IdealInner, None, kinematic=True, module=__name__))
