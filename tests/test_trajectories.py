"""Tests of the reference trajectories against eq. (5) of Ye & Wang (2020).

Derivatives are checked by central differences with step ``H = 1e-4 s``:
the truncation error is ``H^2/6 max|f'''|`` (about 1.7e-9 times the third
derivative) and the rounding error about ``eps max|f| / H`` (~1e-11 for
values of order 10), so an absolute+relative tolerance of 1e-6 leaves a wide
margin while catching any wrong formula, sign or unit.
"""

import math

import numpy as np
import pytest

from wmr_exp.core.trajectories import (
    TRAJECTORIES,
    Circle,
    CsvWaypoints,
    FigureEight,
    Line,
    Reference,
    Sinusoid,
    make_trajectory,
)

H = 1e-4
TOL = 1e-6


def central_difference(trajectory, t, field):
    """Central difference of a Reference field at times ``t``."""
    ahead = getattr(trajectory.evaluate(t + H), field)
    behind = getattr(trajectory.evaluate(t - H), field)
    return (ahead - behind) / (2.0 * H)


def assert_obeys_eq5(trajectory, t, tol=TOL):
    """x_r' = v_r cos theta_r, y_r' = v_r sin theta_r, theta_r' = omega_r, plus v_r', v_r'', omega_r'."""
    ref = trajectory.evaluate(t)
    np.testing.assert_allclose(central_difference(trajectory, t, "x_r"), ref.v_r * np.cos(ref.theta_r), rtol=tol, atol=tol)
    np.testing.assert_allclose(central_difference(trajectory, t, "y_r"), ref.v_r * np.sin(ref.theta_r), rtol=tol, atol=tol)
    np.testing.assert_allclose(central_difference(trajectory, t, "theta_r"), ref.omega_r, rtol=tol, atol=tol)
    np.testing.assert_allclose(central_difference(trajectory, t, "v_r"), ref.dv_r, rtol=tol, atol=tol)
    np.testing.assert_allclose(central_difference(trajectory, t, "dv_r"), ref.ddv_r, rtol=tol, atol=tol)
    np.testing.assert_allclose(central_difference(trajectory, t, "omega_r"), ref.domega_r, rtol=tol, atol=tol)


ANALYTIC = {
    "circle": Circle(),
    "circle_clockwise": Circle(v_r=1.5, omega_r=-0.7, x0=-1.0, y0=0.5, theta0=2.0),
    "straight_circle": Circle(omega_r=0.0),
    "figure_eight": FigureEight(),
    "figure_eight_wide": FigureEight(A=5.0, B=1.0, w=0.9, x0=0.0, y0=0.0),
    "line": Line(),
    "sinusoid": Sinusoid(),
    "sinusoid_steep": Sinusoid(v_x=0.8, A=1.5, w=1.5),
}
GRID = np.linspace(0.0, 40.0, 4001)


@pytest.mark.parametrize("name", ANALYTIC)
def test_analytic_trajectories_obey_eq5(name):
    assert_obeys_eq5(ANALYTIC[name], GRID)


@pytest.mark.parametrize("name", ANALYTIC)
def test_heading_is_continuous_and_pointwise(name):
    trajectory = ANALYTIC[name]
    t = np.linspace(0.0, 40.0, 40001)  # dt = 1 ms
    ref = trajectory.evaluate(t)
    jumps = np.abs(np.diff(ref.theta_r))
    assert jumps.max() <= np.abs(ref.omega_r).max() * 1e-3 * 1.01 + 1e-12
    assert np.all(ref.v_r > 0.0)
    # A single time gives the same value as inside a long array (no unwrap on the samples).
    for k in (0, 12345, 40000):
        single = trajectory.evaluate(t[k])
        assert single.theta_r.shape == ()
        assert float(single.theta_r) == pytest.approx(ref.theta_r[k], abs=1e-12)
        assert float(single.x_r) == pytest.approx(ref.x_r[k], abs=1e-12)


def test_circle_matches_paper():
    circle = Circle()
    ref = circle.evaluate(np.array([0.0]))
    assert (ref.x_r[0], ref.y_r[0], ref.theta_r[0]) == pytest.approx((1.0, 2.0, math.pi / 3))
    t = np.linspace(0.0, 20.0, 2001)  # more than three turns
    ref = circle.evaluate(t)
    np.testing.assert_allclose(ref.v_r, 2.0)
    np.testing.assert_allclose(ref.omega_r, 1.0)
    np.testing.assert_allclose([ref.dv_r, ref.ddv_r, ref.domega_r], 0.0)
    cx, cy = circle.centre
    assert (cx, cy) == pytest.approx((1.0 - 2.0 * math.sin(math.pi / 3), 2.0 + 2.0 * math.cos(math.pi / 3)))
    np.testing.assert_allclose(np.hypot(ref.x_r - cx, ref.y_r - cy), 2.0, atol=1e-12)
    assert circle.radius == 2.0
    np.testing.assert_allclose(ref.theta_r, math.pi / 3 + t, atol=1e-12)  # unwrapped: reaches pi/3 + 20
    # Counter-clockwise: after a quarter turn the heading is pi/3 + pi/2.
    quarter = circle.evaluate(math.pi / 2)
    assert float(quarter.x_r) == pytest.approx(cx + 2.0 * math.sin(math.pi / 3 + math.pi / 2))


def test_circle_straight_limit_matches_line():
    t = np.linspace(-3.0, 7.0, 101)
    a, b = Circle(omega_r=0.0).evaluate(t), Line().evaluate(t)
    for field in ("x_r", "y_r", "theta_r", "v_r", "omega_r"):
        np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=1e-12)
    np.testing.assert_allclose(b.x_r, 1.0 + 2.0 * t * math.cos(math.pi / 3))
    np.testing.assert_allclose(b.y_r, 2.0 + 2.0 * t * math.sin(math.pi / 3))
    # Tiny omega_r is numerically close to the line limit, not a cancellation mess.
    c = Circle(omega_r=1e-12).evaluate(t)
    np.testing.assert_allclose(c.x_r, b.x_r, atol=1e-9)


def test_figure_eight_and_sinusoid_start_and_shape():
    eight = FigureEight()
    ref = eight.evaluate(0.0)
    assert (float(ref.x_r), float(ref.y_r)) == pytest.approx((1.0, 2.0))
    assert float(ref.theta_r) == pytest.approx(math.atan2(3.0, 3.0))
    t = np.linspace(0.0, 2 * math.pi / 0.4, 10001)
    ref = eight.evaluate(t)
    assert ref.x_r.max() == pytest.approx(4.0) and ref.x_r.min() == pytest.approx(-2.0)
    assert ref.y_r.max() == pytest.approx(3.5) and ref.y_r.min() == pytest.approx(0.5)
    # v^2 / w^2 = A^2 c + B^2 (2c - 1)^2 with c = cos^2 s: least at c = 3/8 for A = B = 3.
    assert ref.v_r.min() == pytest.approx(0.4 * math.sqrt(9 * 3 / 8 + 9 / 16), rel=1e-6)
    # Heading swings between atan(B/A) and -pi - atan(B/A), net zero per period.
    assert ref.theta_r.max() == pytest.approx(math.pi / 4, abs=1e-6)
    assert ref.theta_r.min() == pytest.approx(-5 * math.pi / 4, abs=1e-6)
    assert ref.theta_r[-1] == pytest.approx(ref.theta_r[0], abs=1e-9)

    ref = Sinusoid().evaluate(np.array([0.0, math.pi]))  # w t = pi/2 at t = pi
    np.testing.assert_allclose(ref.x_r, [1.0, 1.0 + 1.5 * math.pi])
    np.testing.assert_allclose(ref.y_r, [2.0, 3.0])
    np.testing.assert_allclose(ref.theta_r, [math.atan2(0.5, 1.5), 0.0], atol=1e-12)


@pytest.mark.parametrize(
    ("factory", "param", "value"),
    [
        (Circle, "v_r", -1.0),
        (Circle, "v_r", 0.0),
        (Circle, "omega_r", math.inf),
        (Circle, "x0", math.nan),
        (Circle, "theta0", "north"),
        (Line, "v_r", 0.0),
        (FigureEight, "w", -0.4),
        (FigureEight, "A", 0.0),
        (Sinusoid, "v_x", -1.5),
        (Sinusoid, "A", math.nan),
    ],
)
def test_constructors_reject_bad_parameters(factory, param, value):
    with pytest.raises(ValueError, match=param) as info:
        factory(**{param: value})
    assert repr(value) in str(info.value)


def test_registry_and_factory():
    assert set(TRAJECTORIES) == {"circle", "figure_eight", "line", "sinusoid", "csv"}
    circle = make_trajectory("circle", v_r=1.0, omega_r=0.5)
    assert isinstance(circle, Circle) and circle.radius == 2.0
    assert isinstance(make_trajectory("figure_eight"), FigureEight)
    with pytest.raises(ValueError, match="spiral") as info:
        make_trajectory("spiral")
    for kind in TRAJECTORIES:
        assert kind in str(info.value)


def test_reference_is_frozen():
    ref = Line().evaluate(np.arange(3.0))
    assert isinstance(ref, Reference)
    assert ref.q_r.shape == (3, 3) and ref.mu_r.shape == (3, 2)
    with pytest.raises(AttributeError):
        ref.v_r = np.zeros(3)


# --- CSV waypoints ----------------------------------------------------------


def write_csv(path, header, rows):
    lines = [",".join(header)] + [",".join(str(value) for value in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture
def circle_csv(tmp_path):
    """A circle of radius 2 m (v = 2 m/s, omega = 1 rad/s) sampled at 50 Hz for 10 s."""
    t = np.arange(0.0, 10.0 + 1e-9, 0.02)
    ref = Circle().evaluate(t)
    return write_csv(tmp_path / "circle.csv", ["t", "x", "y"], zip(t, ref.x_r, ref.y_r))


def test_csv_reproduces_known_circle(circle_csv):
    spline = CsvWaypoints(circle_csv)
    exact = Circle()
    t = np.linspace(0.0, 10.0, 5001)
    ref, truth = spline.evaluate(t), exact.evaluate(t)
    error = np.hypot(ref.x_r - truth.x_r, ref.y_r - truth.y_r)
    interior = (t > 0.5) & (t < 9.5)
    assert error.max() < 5e-3 and error[interior].max() < 2e-3  # a few mm, worst at the ends
    np.testing.assert_allclose(ref.theta_r, truth.theta_r, atol=2e-2)
    np.testing.assert_allclose(ref.theta_r[interior], truth.theta_r[interior], atol=5e-3)
    np.testing.assert_allclose(ref.v_r[interior], 2.0, rtol=5e-3)
    np.testing.assert_allclose(ref.omega_r[interior], 1.0, atol=2e-2)
    exact_fit = CsvWaypoints(circle_csv, smoothing=0.0).evaluate(t)  # interpolation
    np.testing.assert_allclose(exact_fit.x_r, truth.x_r, atol=1e-9)
    np.testing.assert_allclose(exact_fit.omega_r, 1.0, atol=1e-5)
    assert ref.theta_r[-1] > ref.theta_r[0] + 9.0  # continuous over more than a turn and a half


def test_csv_obeys_eq5_inside_and_outside(circle_csv):
    spline = CsvWaypoints(circle_csv)
    inside = np.linspace(0.01, 9.99, 2001)
    assert_obeys_eq5(spline, inside, tol=1e-5)
    # Beyond the ends: frozen-velocity arcs of (5), continuous at t_0 and t_end.
    for outside in (np.linspace(-5.0, -0.01, 200), np.linspace(10.01, 15.0, 200)):
        assert_obeys_eq5(spline, outside)
    edges = spline.evaluate(np.array([0.0, 10.0]))
    near = spline.evaluate(np.array([-1e-7, 10.0 + 1e-7]))
    for field in ("x_r", "y_r", "theta_r", "v_r", "omega_r"):
        np.testing.assert_allclose(getattr(near, field), getattr(edges, field), atol=1e-6)
    # Pointwise: a lone sample agrees with a batch, inside and outside the range.
    batch = np.linspace(-5.0, 15.0, 2001)
    theta = spline.evaluate(batch).theta_r
    for k in (0, 250, 1000, 1461, 2000):
        assert float(spline.evaluate(batch[k]).theta_r) == pytest.approx(theta[k], abs=1e-12)


def test_csv_custom_time_column_and_smoothing(tmp_path):
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 20.0, 0.05)
    truth = Sinusoid().evaluate(t)
    noisy = zip(t, truth.x_r + rng.normal(0, 0.01, t.size), truth.y_r + rng.normal(0, 0.01, t.size))
    path = write_csv(tmp_path / "noisy.csv", ["time", "x", "y"], noisy)
    spline = CsvWaypoints(path, smoothing=t.size * 0.01**2, time_column="time")
    ref = spline.evaluate(t)
    assert np.hypot(ref.x_r - truth.x_r, ref.y_r - truth.y_r).max() < 0.02
    assert_obeys_eq5(spline, np.linspace(0.1, 19.8, 500), tol=1e-5)


@pytest.mark.parametrize(
    ("name", "header", "rows", "problem"),
    [
        ("nocol.csv", ["t", "x"], [(i, i) for i in range(10)], "'y' missing"),
        ("decreasing.csv", ["t", "x", "y"], [(i if i != 5 else 3, i, 0) for i in range(10)], "increasing"),
        ("repeated.csv", ["t", "x", "y"], [(min(i, 4), i, 0) for i in range(10)], "increasing"),
        ("few.csv", ["t", "x", "y"], [(i, i, 0) for i in range(5)], "at least 6"),
        ("nan.csv", ["t", "x", "y"], [(i, "nan" if i == 3 else i, 0) for i in range(10)], "not finite"),
        ("text.csv", ["t", "x", "y"], [(i, "abc" if i == 3 else i, 0) for i in range(10)], "not a number"),
        ("still.csv", ["t", "x", "y"], [(i, 1.0, 2.0) for i in range(10)], "stand still"),
        ("noheader.csv", ["0", "1", "2"], [(i, i, 0) for i in range(10)], "'t' missing"),
    ],
)
def test_bad_csv_raises_naming_file(tmp_path, name, header, rows, problem):
    path = write_csv(tmp_path / name, header, rows)
    with pytest.raises(ValueError, match=problem) as info:
        CsvWaypoints(path)
    message = str(info.value)
    assert name in message and "\n" not in message


def test_missing_csv_and_bad_smoothing(tmp_path, circle_csv):
    with pytest.raises(ValueError, match="ghost.csv.*not found"):
        CsvWaypoints(tmp_path / "ghost.csv")
    with pytest.raises(ValueError, match="smoothing"):
        CsvWaypoints(circle_csv, smoothing=-1.0)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="empty.csv.*empty"):
        CsvWaypoints(empty)
