"""toppra and toppra-viscous against closed forms and independent phase-plane references."""

import numpy as np
import pytest

from reference import phase_plane_reference
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify


def problem(name, waypoints, **drives):
    robot = with_drives(name, load_model(name), **drives)
    return PathProblem(name, robot, SplinePath(np.array(waypoints)))


def gap(method, prob, grid, reference, **extra):
    solution = get_method(method).solve(prob, MethodOptions(grid=grid, extra=extra))
    assert solution.status is Status.OK, solution.message
    verdict = verify(prob, solution)
    assert verdict.success, verdict.reason
    return (verdict.duration - reference) / reference, verdict


@pytest.mark.parametrize("armature", [0.0, 0.5])
def test_point_mass_closed_form_and_armature_counted_once(armature):
    prob = problem("point_mass", [[-0.5], [0.5]], armature=[armature])
    closed_form = 2.0 * np.sqrt(1.0 / (10.0 / (2.0 + armature)))
    for grid in (100, 1000):
        relative, verdict = gap("toppra", prob, grid, closed_form)
        assert abs(relative) <= 1e-6  # constant s̈ per phase: the grid represents it exactly
        assert verdict.max_torque_violation <= 1e-9


def test_pendulum_error_falls_with_the_grid():
    prob = problem("pendulum", [[-1.0], [1.0]])
    reference = phase_plane_reference(prob)
    coarse, _ = gap("toppra", prob, 100, reference)
    fine, verdict = gap("toppra", prob, 1000, reference)
    # The interpolation scheme is conservative: never faster than the optimum, first order in 1/N.
    assert 0.0 <= fine < coarse and fine <= coarse / 5
    assert fine <= 2e-4 and verdict.max_torque_violation <= 1e-9


def test_collocation_scheme_is_an_option_and_violates_between_gridpoints():
    prob = problem("pendulum", [[-1.0], [1.0]])
    solution = get_method("toppra").solve(prob, MethodOptions(grid=100, extra={"discretization": "collocation"}))
    assert solution.status is Status.OK and solution.details["discretization"] == "collocation"
    assert verify(prob, solution).max_torque_violation > 1e-4
    with pytest.raises(ValueError, match="discretization: unknown scheme 'spline'"):
        get_method("toppra").solve(prob, MethodOptions(grid=100, extra={"discretization": "spline"}))


def test_viscous_friction_is_unsupported_by_plain_toppra_and_handled_by_the_variant():
    prob = problem("pendulum", [[-1.0], [0.8]], armature=[0.05], viscous_friction=[1.5])
    plain = get_method("toppra").solve(prob, MethodOptions(grid=100))
    assert plain.status is Status.UNSUPPORTED and plain.profile is None
    assert "viscous friction" in plain.message
    reference = phase_plane_reference(prob)
    for grid in (100, 1000):
        relative, verdict = gap("toppra-viscous", prob, grid, reference)
        assert verdict.max_torque_violation <= 1e-3
        assert 0.0 <= relative <= 0.05  # conservative: a little slower than the optimum


def test_viscous_variant_equals_plain_toppra_without_viscous_friction():
    prob = problem("pendulum", [[-1.0], [1.0]], coulomb_friction=[0.3])
    plain = get_method("toppra").solve(prob, MethodOptions(grid=200))
    variant = get_method("toppra-viscous").solve(prob, MethodOptions(grid=200))
    assert np.allclose(plain.profile.path_velocity, variant.profile.path_velocity, rtol=1e-9, atol=1e-12)


def test_coulomb_friction_goes_through_fs_coef():
    prob = problem("pendulum", [[-1.0], [1.0]], coulomb_friction=[0.5])
    reference = phase_plane_reference(prob)
    relative, _ = gap("toppra", prob, 1000, reference)
    assert 0.0 <= relative <= 2e-4

