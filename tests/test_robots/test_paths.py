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
    assert dof == {"asr_twodof": 2, "panda": 7, "pendulum": 1, "planar_2r": 2, "point_mass": 1,
                   "ur10": 6, "ur5": 6, "z1": 6}
    assert robot_names() == sorted(dof)


def test_unknown_robot_lists_the_valid_names():
    with pytest.raises(KeyError, match="valid names: asr_twodof, panda"):
        load_model("ur55")
