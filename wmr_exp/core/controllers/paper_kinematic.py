"""The paper's kinematic (outer) loop (15) and its exact time derivative: outer loop ``paper``."""

from dataclasses import dataclass
from math import atan, cos, sin

from ..fields import num
from ..jit import scalar
from .loop import outer_loop


@dataclass
class PaperOuter:
    """Kinematic loop (15): gains k1 (1/s), k2 (rad/s); the paper's k1 = k2 = 1 (section 5)."""

    k1: float = num(1.0, gt=0.0, unit="1/s", search=(0.05, 20.0, "log"))
    k2: float = num(1.0, gt=0.0, unit="rad/s", search=(0.05, 20.0, "log"))


@scalar
def paper_outer(x_e, y_e, th_e, v, w, v_r, dv_r, ddv_r, w_r, dw_r, k1, k2):
    """Virtual velocities (15) and their exact derivative along the measured motion.

    With delta = -arctan(v_r y_e) and thb = theta_e - delta:

        omega_c = 2 y_e v_r cos(delta + thb/2) - dd/dv_r v_r' - dd/dy_e v_r sin(theta_e)
                  + k2 sin(thb/2) + omega_r
        v_c     = v_r cos(theta_e) + dd/dy_e sin(thb/2) omega_c + k1 x_e

    The derivative (v_c', omega_c') follows by the chain rule through the error
    dynamics (7) with the measured (v, omega) and the reference's v_r', v_r'', omega_r'.

    Returns
    -------
    v_c, omega_c, dv_c, domega_c : float
    """
    a = v_r * y_e
    den = 1.0 + a * a
    delta = -atan(a)
    p = -v_r / den  # d delta / d y_e
    q = -y_e / den  # d delta / d v_r
    h = 0.5 * (th_e - delta)
    sh, ch = sin(h), cos(h)
    cdh, sdh = cos(delta + h), sin(delta + h)
    ste, cte = sin(th_e), cos(th_e)
    w_c = 2.0 * y_e * v_r * cdh - q * dv_r - p * v_r * ste + k2 * sh + w_r
    v_c = v_r * cte + p * sh * w_c + k1 * x_e
    # error dynamics (7)
    dx_e = y_e * w + v_r * cte - v
    dy_e = -x_e * w + v_r * ste
    dth_e = w_r - w
    da = dv_r * y_e + v_r * dy_e
    dden = 2.0 * a * da
    ddelta = -da / den
    dp = -dv_r / den + v_r * dden / (den * den)
    dq = -dy_e / den + y_e * dden / (den * den)
    dh = 0.5 * (dth_e - ddelta)
    dw_c = (2.0 * (dy_e * v_r + y_e * dv_r) * cdh - 2.0 * y_e * v_r * sdh * (ddelta + dh)
            - dq * dv_r - q * ddv_r
            - dp * v_r * ste - p * dv_r * ste - p * v_r * cte * dth_e
            + k2 * ch * dh + dw_r)
    dv_c = (dv_r * cte - v_r * ste * dth_e
            + dp * sh * w_c + p * ch * dh * w_c + p * sh * dw_c + k1 * dx_e)
    return v_c, w_c, dv_c, dw_c


@outer_loop("paper", PaperOuter)
def step(p, z, u):
    """(15) with the gains ``p`` at the sample ``u`` (see :func:`paper_outer`); no state."""
    v_c, w_c, dv_c, dw_c = paper_outer(u.x_e, u.y_e, u.theta_e, u.v, u.omega,
                                       u.v_r, u.dv_r, u.ddv_r, u.omega_r, u.domega_r, p.k1, p.k2)
    return v_c, w_c, dv_c, dw_c, z


@scalar
def lyapunov_v2(x_e, y_e, th_e, v_r):
    """Outer-loop Lyapunov function (28): x_e^2/2 + y_e^2/2 + 2 (1 - cos(thb/2))."""
    thb = th_e + atan(v_r * y_e)
    return 0.5 * x_e * x_e + 0.5 * y_e * y_e + 2.0 * (1.0 - cos(0.5 * thb))
