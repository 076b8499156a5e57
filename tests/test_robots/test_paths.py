import numpy as np
import pytest

from toppbench.robots import SplinePath, random_waypoints
from toppbench.robots.catalog import describe, load_model, robot_names


def test_two_waypoints_give_a_straight_line():
    path = SplinePath(np.array([[0.0, 1.0], [2.0, -1.0]]))
    s = np.linspace(0.0, 1.0, 11)
    assert np.allclose(path.q(s), np.outer(1 - s, [0.0, 1.0]) + np.outer(s, [2.0, -1.0]))
    assert np.allclose(path.dq_ds(s), [[2.0, -2.0]] * s.size)
    assert np.allclose(path.d2q_ds2(s), 0.0)


def test_spline_interpolates_waypoints_at_uniform_knots():
    waypoints = np.array([[0.0], [1.0], [0.0], [2.0], [1.0]])
    path = SplinePath(waypoints)
    assert np.allclose(path.q(np.linspace(0.0, 1.0, 5)), waypoints)
    # Derivatives agree with finite differences.
    s, h = np.array([0.37]), 1e-6
    assert np.allclose(path.dq_ds(s), (path.q(s + h) - path.q(s - h)) / (2 * h), atol=1e-6)
    assert np.allclose(path.d2q_ds2(s), (path.dq_ds(s + h) - path.dq_ds(s - h)) / (2 * h), atol=1e-5)


def test_random_waypoints_are_seeded_and_inside_the_fraction():
    lower, upper = np.array([-2.0, 0.0]), np.array([2.0, 1.0])
    a = random_waypoints(lower, upper, seed=4, count=6, range_fraction=0.5)
    b = random_waypoints(lower, upper, seed=4, count=6, range_fraction=0.5)
    c = random_waypoints(lower, upper, seed=5, count=6, range_fraction=0.5)
    assert a.shape == (6, 2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    assert np.all(np.abs(a[:, 0]) <= 1.0) and np.all(np.abs(a[:, 1] - 0.5) <= 0.25)


def test_catalog_has_the_promised_robots():
    dof = {row["name"]: row["dof"] for row in describe()}
    assert dof == {"asr_twodof": 2, "bravo7_no_ee": 6, "kinova": 6, "panda": 7, "pendulum": 1, "planar_2r": 2,
                   "point_mass": 1, "so101": 5, "talos_arm": 6, "ur10": 6, "ur3": 6, "ur5": 6, "xarm7": 7, "z1": 6}
    assert robot_names() == sorted(dof)


def test_unknown_robot_lists_the_valid_names():
    with pytest.raises(KeyError, match="valid names: asr_twodof, bravo7_no_ee, kinova, panda"):
        load_model("ur55")


def test_a_path_without_repeated_waypoints_is_the_single_not_a_knot_spline():
    from scipy.interpolate import CubicSpline

    waypoints = np.array([[0.0, 1.0], [1.0, -0.5], [0.0, 0.3], [2.0, 0.3], [1.0, 1.0]])
    path = SplinePath(waypoints)
    spline = CubicSpline(np.linspace(0.0, 1.0, 5), waypoints, bc_type="not-a-knot", axis=0)
    s = np.linspace(0.0, 1.0, 101)
    assert np.array_equal(path.q(s), spline(s))
    assert np.array_equal(path.dq_ds(s), spline.derivative(1)(s))
    assert np.array_equal(path.d2q_ds2(s), spline.derivative(2)(s))
    assert np.array_equal(path.knots, np.linspace(0.0, 1.0, 5)) and path.stops.size == 0


def test_a_repeated_waypoint_is_a_stop():
    waypoints = np.array([[0.0, 1.0], [1.0, -0.5], [2.0, 0.0], [2.0, 0.0], [0.5, 0.5], [1.0, 1.0]])
    path = SplinePath(waypoints)
    # The repeat counts once for the knots, uniform over the five distinct waypoints.
    assert np.array_equal(path.knots, np.linspace(0.0, 1.0, 5))
    assert np.array_equal(path.stops, [0.5])
    assert np.allclose(path.q(path.knots), np.delete(waypoints, 3, axis=0), atol=1e-14)
    # At rest at the stop from both sides; d²q/ds² may jump there.
    eps = 1e-9
    assert np.max(np.abs(path.dq_ds(np.array([0.5 - eps, 0.5, 0.5 + eps])))) <= 1e-7
    # Twice continuously differentiable at the other interior knots.
    for knot in (0.25, 0.75):
        around = np.array([knot - 1e-12, knot + 1e-12])
        assert np.allclose(*path.dq_ds(around), atol=1e-9)
        assert np.allclose(*path.d2q_ds2(around), atol=1e-8)
    # Each piece is a cubic spline with a clamped end at the stop and not-a-knot at the path's end:
    # d²q/ds² is one straight line across its interior knot (the third derivative continuous).
    for knot in (0.25, 0.75):
        low, mid, high = path.d2q_ds2(np.array([knot - 0.2, knot, knot + 0.2]))
        assert np.allclose(high - mid, mid - low, atol=1e-9)


def test_out_and_back_with_a_repeated_waypoint_is_the_parabola_twice():
    # A piece of two waypoints with one stop is the parabola with zero slope at the stop, so
    # [0, d, d, 0] is the same motion as the three-waypoint parabola [0, d, 0].
    d = 0.7
    s = np.linspace(0.0, 1.0, 201)
    repeated, parabola = SplinePath(np.array([[0.0], [d], [d], [0.0]])), SplinePath(np.array([[0.0], [d], [0.0]]))
    assert np.allclose(repeated.q(s), 4.0 * d * s[:, None] * (1.0 - s[:, None]), atol=1e-14)
    assert np.allclose(repeated.q(s), parabola.q(s), atol=1e-14)
    assert np.array_equal(repeated.stops, [0.5]) and parabola.stops.size == 0


def test_all_waypoints_equal_is_refused():
    with pytest.raises(ValueError, match="zero-length"):
        SplinePath(np.array([[0.5, 0.5], [0.5, 0.5], [0.5, 0.5]]))
