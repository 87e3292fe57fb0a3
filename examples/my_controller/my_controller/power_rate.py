"""Power-rate reaching law on a linear surface (Gao & Hung 1993, "Variable structure control
of nonlinear systems: a new approach", IEEE Trans. Ind. Electron. 40(1)): inner loop ``power_rate``.

Per channel, on s = mu_e + lambda int mu_e dt,

    tau = G^-1 (mu_c' + lambda mu_e + K |s|^alpha sgn(s)),   0 < alpha < 1,

so that on the nominal plant s' = -K |s|^alpha sgn(s): s reaches 0 in the finite time
|s(0)|^(1 - alpha) / (K (1 - alpha)), with a reaching speed that falls as s nears 0 (less
chattering than K sgn(s)).

Besides the shared columns s_1, s_2 the loop logs two signals of its own, the reaching time
left from the present surface value, |s|^(1 - alpha) / (K (1 - alpha)) per channel (s): in
timeseries.parquet as columns ``t_reach_v`` and ``t_reach_omega``, in run.mcap on ``/loop/inner``.
"""

from dataclasses import dataclass

from wmr_exp.core.controllers import inner_loop, num, scalar
from wmr_exp.core.model import g_inverse, sign


@dataclass
class PowerRate:
    """Surface gain lambda (1/s), reaching gain K and the power alpha of the reaching law."""

    lam: float = num(5.0, gt=0.0, unit="1/s")
    k: float = num(2.0, gt=0.0, unit="m/s^2")
    alpha: float = num(0.5, gt=0.0, lt=1.0)


@scalar
def reaching(s, k, alpha):
    """K |s|^alpha sgn(s)."""
    return k * abs(s) ** alpha * sign(s)


@scalar
def reaching_time(s, k, alpha):
    """The time s' = -K |s|^alpha sgn(s) takes from s to 0: |s|^(1 - alpha) / (K (1 - alpha))."""
    return abs(s) ** (1.0 - alpha) / (k * (1.0 - alpha))


@inner_loop("power_rate", PowerRate, state=("int_v", "int_omega"), columns=("s_1", "s_2"),
            signals=(("t_reach_v", "s"), ("t_reach_omega", "s")))
def step(p, z, u):
    """One control period: the surface, the torque, and the surface integral advanced by dt;
    records the columns s_1, s_2, then the signals t_reach_v, t_reach_omega."""
    s1 = u.v_e + p.lam * z.int_v
    s2 = u.omega_e + p.lam * z.int_omega
    a_v = u.dv_c + p.lam * u.v_e + reaching(s1, p.k, p.alpha)
    a_w = u.domega_c + p.lam * u.omega_e + reaching(s2, p.k, p.alpha)
    tau_1, tau_2 = g_inverse(a_v, a_w, u.m, u.I, u.b, u.r)
    return (tau_1, tau_2, (z.int_v + u.dt * u.v_e, z.int_omega + u.dt * u.omega_e),
            (s1, s2, reaching_time(s1, p.k, p.alpha), reaching_time(s2, p.k, p.alpha)))
