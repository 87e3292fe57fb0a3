"""Tests of wmr_exp.core.model: tracking error (6), angle wrapping, sign/sig, G^-1 and the
plant right-hand side (4), (10)-(12).

Expected values are worked out by hand (rotations of simple vectors) or by an
independent numpy construction of M_bar and B_bar from SPEC §1; nothing is copied
from the code's output. Each check runs on a Numba-compiled copy and on the
plain-Python ``.py_func`` so that both paths are covered.
"""

import math

import numpy as np
import pytest

from wmr_exp.core.jit import compiled
from wmr_exp.core.model import g_inverse, plant_rhs, sig, sign, tracking_error, wrap_angle

PI = math.pi


def both(fn):
    """The compiled routine (as the engines compile it) and its plain-Python original."""
    return [compiled(fn), fn.py_func]


# ------------------------------------------------------------------ tracking error (6)
# (robot x, y, theta), (reference x_r, y_r, theta_r), expected (x_e, y_e, theta_e)
HAND_CASES = [
    # robot at the origin facing +y; reference 1 m along +x is 1 m to the robot's right:
    # x_e = 0 (nothing ahead), y_e = -1 (right is negative y in the robot frame)
    ((0.0, 0.0, PI / 2), (1.0, 0.0, 0.0), (0.0, -1.0, -PI / 2)),
    # robot facing +x: the world frame is the robot frame
    ((0.0, 0.0, 0.0), (2.0, -3.0, 0.5), (2.0, -3.0, 0.5)),
    # robot at (1, 1) facing 45 deg, reference at (2, 2): straight ahead at sqrt(2)
    ((1.0, 1.0, PI / 4), (2.0, 2.0, PI), (math.sqrt(2.0), 0.0, 3 * PI / 4)),
    # robot facing -x: a reference at +x is behind it
    ((0.0, 0.0, PI), (1.0, 0.0, PI), (-1.0, 0.0, 0.0)),
    # robot at (1, 2) facing -y: its left is world +x, so the reference at (0, 2) (world -x
    # of it) is 1 m to its right: y_e = -1
    ((1.0, 2.0, -PI / 2), (0.0, 2.0, 0.0), (0.0, -1.0, PI / 2)),
    # heading difference 3 pi wraps to pi; unwrapped robot heading 4 pi = 0
    ((0.0, 0.0, 4 * PI), (0.0, 1.0, 7 * PI), (0.0, 1.0, PI)),
]


@pytest.mark.parametrize("fn", both(tracking_error))
@pytest.mark.parametrize("robot, ref, expected", HAND_CASES)
def test_tracking_error_hand_cases(fn, robot, ref, expected):
    got = fn(*robot, *ref)
    assert got == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize("fn", both(tracking_error))
def test_tracking_error_is_invariant_under_rigid_motions(fn):
    """(6) is the reference seen from the robot: moving and rotating both together changes
    nothing (up to 2 pi in theta_e, which is wrapped)."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        x, y, th, xr, yr, thr = rng.uniform(-5, 5, 6)
        phi, tx, ty = rng.uniform(-4, 4, 3)
        c, s = math.cos(phi), math.sin(phi)
        moved = (c * x - s * y + tx, s * x + c * y + ty, th + phi,
                 c * xr - s * yr + tx, s * xr + c * yr + ty, thr + phi)
        a, b = fn(x, y, th, xr, yr, thr), fn(*moved)
        assert a[:2] == pytest.approx(b[:2], abs=1e-10)
        assert math.cos(a[2] - b[2]) == pytest.approx(1.0, abs=1e-12)
        # distance is preserved by the rotation into the robot frame
        assert math.hypot(a[0], a[1]) == pytest.approx(math.hypot(xr - x, yr - y), rel=1e-12)


# ------------------------------------------------------------------ wrap_angle: (-pi, pi]
@pytest.mark.parametrize("fn", both(wrap_angle))
@pytest.mark.parametrize("a, expected", [
    (0.0, 0.0), (0.5, 0.5), (-0.5, -0.5),
    (PI, PI), (-PI, PI), (3 * PI, PI), (-3 * PI, PI),
    (2 * PI, 0.0), (-2 * PI, 0.0),
    (PI + 0.25, -PI + 0.25), (-PI - 0.25, PI - 0.25),
    (7.0, 7.0 - 2 * PI), (-7.0, -7.0 + 2 * PI), (100.0, 100.0 - 32 * PI),
])
def test_wrap_angle_values(fn, a, expected):
    got = fn(a)
    assert got == pytest.approx(expected, abs=1e-12)
    assert -PI < got <= PI


@pytest.mark.parametrize("fn", both(wrap_angle))
def test_wrap_angle_range_and_congruence(fn):
    rng = np.random.default_rng(3)
    for a in np.concatenate([rng.uniform(-50, 50, 300), [PI, -PI, 5 * PI, -5 * PI]]):
        w = fn(float(a))
        assert -PI < w <= PI
        turns = (a - w) / (2 * PI)
        assert turns == pytest.approx(round(turns), abs=1e-9)


# ------------------------------------------------------------------ sign and sig^e
@pytest.mark.parametrize("fn", both(sign))
def test_sign(fn):
    assert fn(0.0) == 0.0
    assert fn(-0.0) == 0.0
    assert fn(3.2) == 1.0
    assert fn(-1e-300) == -1.0
    assert fn(1e-300) == 1.0


@pytest.mark.parametrize("fn", both(sig))
@pytest.mark.parametrize("z, e, expected", [
    (4.0, 0.5, 2.0),
    (-4.0, 0.5, -2.0),
    (-8.0, 1.0 / 3.0, -2.0),
    (-2.0, 2.0, -4.0),       # sig keeps the sign, unlike z**2
    (3.0, 1.0, 3.0),
    (0.0, 0.5, 0.0),
    (0.0, 4.0 / 3.0, 0.0),
    (27.0, 4.0 / 3.0, 81.0),
])
def test_sig(fn, z, e, expected):
    assert fn(z, e) == pytest.approx(expected, rel=1e-12, abs=1e-15)


# ------------------------------------------------------------------ G = M_bar^-1 B_bar
def g_matrix(m, inertia, b, r):
    """G from SPEC §1, built independently: M_bar = diag(m, I), B_bar = (1/r)[[1, 1], [b, -b]]."""
    m_bar = np.diag([m, inertia])
    b_bar = (1.0 / r) * np.array([[1.0, 1.0], [b, -b]])
    return np.linalg.solve(m_bar, b_bar)


@pytest.mark.parametrize("fn", both(g_inverse))
def test_g_inverse_inverts_G(fn):
    rng = np.random.default_rng(5)
    for _ in range(100):
        m, inertia, b, r = rng.uniform(0.5, 10), rng.uniform(0.1, 5), rng.uniform(0.05, 1), rng.uniform(0.01, 0.3)
        a = rng.uniform(-20, 20, 2)
        tau = np.array(fn(a[0], a[1], m, inertia, b, r))
        assert g_matrix(m, inertia, b, r) @ tau == pytest.approx(a, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("fn", both(g_inverse))
def test_g_inverse_hand_values(fn):
    m, inertia, b, r = 4.0, 2.5, 0.25, 0.05
    # pure forward acceleration 1 m/s^2 needs a force m = 4 N, i.e. 2 N per wheel, tau = 2 N * r
    assert fn(1.0, 0.0, m, inertia, b, r) == pytest.approx((0.1, 0.1), rel=1e-12)
    # pure angular acceleration 1 rad/s^2 needs I = 2.5 N m = b (F_1 - F_2): F_1 = -F_2 = 5 N,
    # tau_1 (right) = +0.25 N m, tau_2 (left) = -0.25 N m (right wheel forward turns left, CCW)
    assert fn(0.0, 1.0, m, inertia, b, r) == pytest.approx((0.25, -0.25), rel=1e-12)


# ------------------------------------------------------------------ plant (4), (10)-(12)
@pytest.mark.parametrize("fn", both(plant_rhs))
def test_plant_rhs_matches_model(fn):
    rng = np.random.default_rng(8)
    for _ in range(100):
        th, v, w = rng.uniform(-7, 7), rng.uniform(-3, 3), rng.uniform(-3, 3)
        tau = rng.uniform(-5, 5, 2)
        m, inertia, b, r = rng.uniform(0.5, 10), rng.uniform(0.1, 5), rng.uniform(0.05, 1), rng.uniform(0.01, 0.3)
        tau_d = rng.uniform(-3, 3, 2)
        got = np.array(fn(th, v, w, tau[0], tau[1], m, inertia, b, r, tau_d[0], tau_d[1]))
        m_bar = np.diag([m, inertia])
        b_bar = (1.0 / r) * np.array([[1.0, 1.0], [b, -b]])
        mu_dot = np.linalg.solve(m_bar, b_bar @ tau - tau_d)  # SPEC §1: mu' = M^-1 (B tau - tau_d)
        expected = np.array([v * math.cos(th), v * math.sin(th), w, mu_dot[0], mu_dot[1]])
        assert got == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("fn", both(plant_rhs))
def test_plant_rhs_hand_values(fn):
    m, inertia, b, r = 4.0, 2.5, 0.25, 0.05
    # both wheels 1 N m: force 2 / 0.05 = 40 N, minus a 8 N drag along the heading: v' = 32 / 4 = 8
    got = fn(PI / 2, 2.0, 0.0, 1.0, 1.0, m, inertia, b, r, 8.0, 0.0)
    assert got == pytest.approx((0.0, 2.0, 0.0, 8.0, 0.0), abs=1e-12)
    # opposite torques: b (tau_1 - tau_2) / r = 0.25 * 2 / 0.05 = 10 N m, disturbance torque 5 N m:
    # omega' = (10 - 5) / 2.5 = 2 rad/s^2 (counter-clockwise for a stronger right wheel)
    got = fn(0.0, 0.0, 1.5, 1.0, -1.0, m, inertia, b, r, 0.0, 5.0)
    assert got == pytest.approx((0.0, 0.0, 1.5, 0.0, 2.0), abs=1e-12)
    # a disturbance alone decelerates: F_d = 4 N on m = 4 kg gives v' = -1
    got = fn(PI, 1.0, 0.0, 0.0, 0.0, m, inertia, b, r, 4.0, 0.0)
    assert got == pytest.approx((-1.0, 0.0, 0.0, -1.0, 0.0), abs=1e-12)


def test_scalar_routines_called_from_python_run_their_python_code():
    # the engines compile these; from Python they must run (not crash) and equal py_func
    args = (0.3, 1.0, -0.5, 0.7, 0.2, 4.0, 1.5, 0.3, 0.05, 0.4, -0.1)
    assert plant_rhs(*args) == plant_rhs.py_func(*args)
    assert sign(-3.0) == -1.0 and sig(-4.0, 0.5) == -2.0
