"""Path-projected dynamics (eq. 9) against the robot's inverse dynamics, for every catalog robot."""

import numpy as np
import pinocchio as pin
import pytest

from toppbench.robots import PathProblem, SplinePath, random_waypoints, with_drives
from toppbench.robots.catalog import load_model, robot_names


def _problem_with_drives(name: str, seed: int) -> PathProblem:
    model = load_model(name)
    rng = np.random.default_rng(seed)
    n = model.nv
    robot = with_drives(
        name,
        model,
        armature=rng.uniform(0.01, 0.5, n),
        viscous_friction=rng.uniform(0.1, 2.0, n),
        coulomb_friction=rng.uniform(0.1, 1.0, n),
    )
    waypoints = random_waypoints(*robot.path_range, seed, 5, 0.4)
    return PathProblem(f"{name}-drives", robot, SplinePath(waypoints))


@pytest.mark.parametrize("name", robot_names())
def test_path_dynamics_reproduce_inverse_dynamics(name):
    problem = _problem_with_drives(name, seed=7)
    rng = np.random.default_rng(11)
    s = np.sort(rng.uniform(0.0, 1.0, 25))
    sd = rng.uniform(0.05, 3.0, s.size)  # moving, so Coulomb friction has a definite sign
    sdd = rng.uniform(-5.0, 5.0, s.size)
    projected = problem.path_dynamics(s).torque(sdd, sd)
    path = problem.path
    tangent = path.dq_ds(s)
    direct = problem.robot.inverse_dynamics(
        path.q(s), tangent * sd[:, None], tangent * sdd[:, None] + path.d2q_ds2(s) * (sd**2)[:, None]
    )
    scale = np.maximum(np.abs(direct), problem.torque_limit)
    assert np.max(np.abs(projected - direct) / scale) <= 1e-9


@pytest.mark.parametrize("name", robot_names())
def test_inertia_term_is_mass_matrix_times_tangent(name):
    """m(s) = M(q) q' with M from CRBA on a fresh data (CRBA includes the armature)."""
    problem = _problem_with_drives(name, seed=3)
    s = np.linspace(0.0, 1.0, 7)
    dynamics = problem.path_dynamics(s)
    model = problem.robot.model
    data = model.createData()
    for i, qi in enumerate(problem.robot.configuration(problem.path.q(s))):
        mass = pin.crba(model, data, qi)
        mass = np.triu(mass) + np.triu(mass, 1).T
        expected = mass @ problem.path.dq_ds(s)[i]
        assert np.allclose(dynamics.inertia[i], expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", ["planar_2r", "ur5", "panda", "kinova"])
def test_quadratic_term_is_curvature_plus_coriolis(name):
    """n(s) = M q'' + C(q, q') q', with C q' = rnea(q, q', 0) - rnea(q, 0, 0) on a fresh data."""
    problem = _problem_with_drives(name, seed=5)
    s = np.linspace(0.05, 0.95, 5)
    dynamics = problem.path_dynamics(s)
    model = problem.robot.model
    data = model.createData()
    zero = np.zeros(model.nv)
    for i, qi in enumerate(problem.robot.configuration(problem.path.q(s))):
        tangent, curvature = problem.path.dq_ds(s)[i], problem.path.d2q_ds2(s)[i]
        coriolis = pin.rnea(model, data, qi, tangent, zero) - pin.rnea(model, data, qi, zero, zero)
        mass = pin.crba(model, data, qi)
        mass = np.triu(mass) + np.triu(mass, 1).T
        assert np.allclose(dynamics.quadratic[i], mass @ curvature + coriolis, rtol=1e-10, atol=1e-10)


def test_armature_is_counted_once():
    """A point mass with armature a behaves exactly like one with mass m + a and none."""
    armature = 0.75
    with_armature = with_drives("pm", load_model("point_mass"), armature=[armature])
    heavier_model = load_model("point_mass")
    heavier_model.inertias[1] = pin.Inertia(2.0 + armature, np.zeros(3), np.eye(3) * 1e-3)
    heavier = with_drives("pm-heavy", heavier_model)
    q, qd, qdd = np.array([0.1]), np.array([0.3]), np.array([2.0])
    assert with_armature.inverse_dynamics(q, qd, qdd) == pytest.approx(heavier.inverse_dynamics(q, qd, qdd), rel=1e-14)
    assert with_armature.inverse_dynamics(q, qd, qdd)[0] == pytest.approx((2.0 + armature) * 2.0, rel=1e-14)


def test_friction_terms():
    robot = with_drives("pm", load_model("point_mass"), viscous_friction=[0.5], coulomb_friction=[0.2])
    q = np.array([0.0])
    assert robot.inverse_dynamics(q, np.array([2.0]), np.array([0.0]))[0] == pytest.approx(0.5 * 2.0 + 0.2)
    assert robot.inverse_dynamics(q, np.array([-2.0]), np.array([0.0]))[0] == pytest.approx(-0.5 * 2.0 - 0.2)
    # At rest Coulomb friction is set-valued: zero unless a motion direction is given.
    assert robot.inverse_dynamics(q, np.array([0.0]), np.array([0.0]))[0] == 0.0
    assert robot.inverse_dynamics(q, np.array([0.0]), np.array([0.0]), motion_direction=np.array([-1.0]))[0] == -0.2


@pytest.mark.parametrize("name", robot_names())
def test_rnea_batch_is_the_loop_bitwise(name):
    """One batch call gives bitwise the values of one RNEA call per state."""
    problem = _problem_with_drives(name, seed=5)
    rng = np.random.default_rng(13)
    robot, count = problem.robot, 40
    q = problem.path.q(rng.uniform(0.0, 1.0, count))
    qd, qdd = rng.normal(size=(2, count, robot.dof))
    looped = np.array([robot.rnea(*state) for state in zip(q, qd, qdd)])
    assert np.array_equal(robot.rnea_batch(q, qd, qdd), looped)
    assert robot.rnea_batch(q[:0], qd[:0], qdd[:0]).shape == (0, robot.dof)


@pytest.mark.parametrize("name", robot_names())
def test_path_dynamics_batch_is_the_former_loop_bitwise(name):
    """path_dynamics (one batch) equals the per-sample gravity and RNEA calls it replaced."""
    problem = _problem_with_drives(name, seed=9)
    s = np.linspace(0.0, 1.0, 33)
    dynamics = problem.path_dynamics(s)
    robot, path = problem.robot, problem.path
    zero = np.zeros(robot.dof)
    for i, (q, tangent, curvature) in enumerate(zip(path.q(s), path.dq_ds(s), path.d2q_ds2(s))):
        gravity = robot.gravity(q)
        assert np.array_equal(dynamics.gravity[i], gravity)
        assert np.array_equal(dynamics.inertia[i], robot.rnea(q, zero, tangent) - gravity)
        assert np.array_equal(dynamics.quadratic[i], robot.rnea(q, tangent, curvature) - gravity)


def test_robot_with_a_batch_pool_pickles():
    """The batch's Pinocchio pool does not pickle: a robot that used it still does, and the copy batches."""
    import pickle

    problem = _problem_with_drives("ur5", seed=1)
    s = np.linspace(0.0, 1.0, 5)
    before = problem.path_dynamics(s)
    copy = pickle.loads(pickle.dumps(problem))
    after = copy.path_dynamics(s)
    assert np.array_equal(before.inertia, after.inertia) and np.array_equal(before.quadratic, after.quadratic)
