"""wmr_exp.core.integrator.rk4_step against closed forms (RK4 is exact for polynomial
solutions of degree <= 4), plus friction acting as viscous drag."""

import math

import pytest

from wmr_exp.core.integrator import rk4_step
from wmr_exp.core.jit import compiled

M, INERTIA, B, R = 4.0, 2.5, 0.3, 0.05


def step(fn, dt, state, tau, d=((0.0, 0.0),) * 3, fric=(0.0, 0.0, 0.0, 0.0)):
    (f0, t0), (f1, t1), (f2, t2) = d
    return fn(dt, *state, *tau, M, M, M, INERTIA, INERTIA, INERTIA, B, R, f0, t0, f1, t1, f2, t2, *fric)


@pytest.mark.parametrize("fn", [compiled(rk4_step), rk4_step.py_func])
def test_straight_line_constant_acceleration(fn):
    # equal torques: force 2 tau / r along the heading, no turning; x = x0 + cos(th) (v0 t + a t^2 / 2)
    th, v0, tau, dt = 0.7, 0.4, 0.02, 0.01
    a = 2 * tau / R / M
    x, y, th1, v, w = step(fn, dt, (1.0, -2.0, th, v0, 0.0), (tau, tau))
    s = v0 * dt + 0.5 * a * dt * dt
    assert x == pytest.approx(1.0 + math.cos(th) * s, abs=1e-15)
    assert y == pytest.approx(-2.0 + math.sin(th) * s, abs=1e-15)
    assert (th1, w) == (th, 0.0)
    assert v == pytest.approx(v0 + a * dt, abs=1e-15)


@pytest.mark.parametrize("fn", [compiled(rk4_step), rk4_step.py_func])
def test_turning_in_place_with_a_ramp_disturbance_torque(fn):
    # opposite torques: torque 2 b tau / r; T_d ramps linearly over the step (t, t + dt/2, t + dt)
    tau, dt, w0, c = 0.01, 0.02, 0.3, 0.5
    d = ((0.0, 0.0), (0.0, c * dt / 2), (0.0, c * dt))
    x, y, th, v, w = step(fn, dt, (0.0, 0.0, 0.1, 0.0, w0), (tau, -tau), d)
    alpha = 2 * B * tau / R / INERTIA          # omega' = alpha - c t / I
    assert (x, y, v) == (0.0, 0.0, 0.0)
    assert w == pytest.approx(w0 + alpha * dt - c * dt ** 2 / (2 * INERTIA), abs=1e-15)
    assert th == pytest.approx(0.1 + w0 * dt + alpha * dt ** 2 / 2 - c * dt ** 3 / (6 * INERTIA), abs=1e-15)


def test_viscous_friction_is_exponential_decay():
    # v' = -c_v v / m: over 100 steps RK4 matches exp(-c_v t / m) to its 4th-order accuracy
    c_v, dt = 2.0, 0.01
    state = (0.0, 0.0, 0.0, 1.0, 0.0)
    for _ in range(100):
        state = step(rk4_step.py_func, dt, state, (0.0, 0.0), fric=(c_v, 0.0, 0.0, 0.0))
    assert state[3] == pytest.approx(math.exp(-c_v * 1.0 / M), rel=1e-9)
    assert state[0] == pytest.approx(M / c_v * (1 - math.exp(-c_v / M)), rel=1e-9)
