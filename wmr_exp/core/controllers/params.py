"""Parameters of each loop, as validated config dataclasses (SPEC §1, §4 defaults)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fields import choice, num, vector
from . import ADAPTATION_MODES


@dataclass
class PaperOuter:
    """Kinematic loop (15): gains k1 (1/s), k2 (rad/s)."""

    k1: float = num(1.0, gt=0.0, unit="1/s", search=(0.05, 20.0, "log"))
    k2: float = num(1.0, gt=0.0, unit="rad/s", search=(0.05, 20.0, "log"))

    def array(self):
        return np.array([self.k1, self.k2])


@dataclass
class KanayamaOuter:
    """Kanayama 1991 gains K_x (1/s), K_y (1/m^2), K_theta (1/m)."""

    k_x: float = num(1.0, gt=0.0, unit="1/s", search=(0.05, 20.0, "log"))
    k_y: float = num(1.0, gt=0.0, unit="1/m^2", search=(0.05, 20.0, "log"))
    k_theta: float = num(2.0, gt=0.0, unit="1/m", search=(0.05, 20.0, "log"))

    def array(self):
        return np.array([self.k_x, self.k_y, self.k_theta])


@dataclass
class AsmcInner:
    """ASMC (18)-(23). eps_i, eta_i default to the paper's simulated values, which lie
    outside the ranges 0 < eps_i, eta_i < 1 its proof assumes (SPEC §1); they are accepted."""

    beta1: float = num(5.0, gt=0.0, search=(0.1, 50.0, "log"))
    beta2: float = num(1.0, gt=0.0, search=(0.1, 50.0, "log"))
    sigma1: float = num(2.0, gt=0.0, search=(0.01, 50.0, "log"))
    sigma2: float = num(1.0, gt=0.0, search=(0.01, 50.0, "log"))
    eps1: float = num(4.0 / 3.0, gt=0.0, search=(0.1, 2.0, "linear"))
    eps2: float = num(0.5, gt=0.0, search=(0.1, 2.0, "linear"))
    eta1: float = num(1.5, gt=0.0, search=(0.1, 2.0, "linear"))
    eta2: float = num(1.1, gt=0.0, search=(0.1, 2.0, "linear"))
    adaptation: str = choice("plain", ADAPTATION_MODES)
    iota: float = num(0.01, gt=0.0, search=(0.001, 0.5, "log"))
    xi_init: list = vector([0.0, 0.0, 0.0], 3, ge=0.0)

    def array(self):
        return np.array([self.beta1, self.beta2, self.sigma1, self.sigma2, self.eps1, self.eps2,
                         self.eta1, self.eta2, ADAPTATION_MODES[self.adaptation], self.iota])


@dataclass
class SmcInner:
    """Classic SMC: lambda (1/s), K (m/s^2 and rad/s^2), boundary layer phi (0 = sign)."""

    lam: float = num(5.0, gt=0.0, unit="1/s", search=(0.1, 50.0, "log"))
    k: float = num(2.0, ge=0.0, unit="m/s^2", search=(0.01, 50.0, "log"))
    phi: float = num(0.0, ge=0.0, search=(0.001, 1.0, "log"))

    def array(self):
        return np.array([self.lam, self.k, self.phi])


@dataclass
class VelocityInner:
    """Plain velocity loop gain K_p (1/s)."""

    k_p: float = num(10.0, gt=0.0, unit="1/s", search=(0.5, 200.0, "log"))

    def array(self):
        return np.array([self.k_p])


@dataclass
class IdealInner:
    """mu = mu_c exactly: the kinematic model alone."""

    def array(self):
        return np.zeros(1)


OUTER_PARAMS = {"paper": PaperOuter, "kanayama": KanayamaOuter}
INNER_PARAMS = {"asmc": AsmcInner, "smc": SmcInner, "velocity": VelocityInner, "ideal": IdealInner}
