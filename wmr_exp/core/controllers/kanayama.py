"""Kanayama et al. 1991 kinematic tracking law (the paper's ref. [14]): outer loop ``kanayama``."""

from dataclasses import dataclass
from math import cos, sin

from ..fields import num
from ..jit import scalar
from .loop import outer_loop


@dataclass
class KanayamaOuter:
    """Gains K_x (1/s), K_y (1/m^2), K_theta (1/m); critically damped about the circle (SPEC §4)."""

    k_x: float = num(1.0, gt=0.0, unit="1/s", search=(0.05, 20.0, "log"))
    k_y: float = num(1.0, gt=0.0, unit="1/m^2", search=(0.05, 20.0, "log"))
    k_theta: float = num(2.0, gt=0.0, unit="1/m", search=(0.05, 20.0, "log"))


@scalar
def kanayama_outer(x_e, y_e, th_e, v, w, v_r, dv_r, w_r, dw_r, k_x, k_y, k_th):
    """v_c = v_r cos(theta_e) + K_x x_e, omega_c = omega_r + v_r (K_y y_e + K_theta sin(theta_e)).

    Also returns the exact derivative along the measured motion, through (7).
    """
    ste, cte = sin(th_e), cos(th_e)
    v_c = v_r * cte + k_x * x_e
    w_c = w_r + v_r * (k_y * y_e + k_th * ste)
    dx_e = y_e * w + v_r * cte - v
    dy_e = -x_e * w + v_r * ste
    dth_e = w_r - w
    dv_c = dv_r * cte - v_r * ste * dth_e + k_x * dx_e
    dw_c = dw_r + dv_r * (k_y * y_e + k_th * ste) + v_r * (k_y * dy_e + k_th * cte * dth_e)
    return v_c, w_c, dv_c, dw_c


@outer_loop("kanayama", KanayamaOuter)
def step(p, z, u):
    """Kanayama's law with the gains ``p`` at the sample ``u``; no state."""
    v_c, w_c, dv_c, dw_c = kanayama_outer(u.x_e, u.y_e, u.theta_e, u.v, u.omega,
                                          u.v_r, u.dv_r, u.omega_r, u.domega_r, p.k_x, p.k_y, p.k_theta)
    return v_c, w_c, dv_c, dw_c, z
