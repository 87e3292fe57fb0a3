"""Kanayama et al. 1991 kinematic tracking law (the paper's ref. [14])."""

from math import cos, sin

from ..jit import scalar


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
