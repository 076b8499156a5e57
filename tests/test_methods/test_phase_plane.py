"""The shared phase-plane tools against point-wise evaluation."""

import numpy as np
import pytest

from reference import acceleration_bounds
from toppbench.methods.phase_plane.mvc import maximum_velocity_curve
from toppbench.methods.phase_plane.rows import PointEvaluator
from toppbench.methods.phase_plane.table import ChebyshevDynamics
from toppbench.problem_file import problem_from_mapping


@pytest.mark.parametrize("robot, drives", [("planar_2r", {}), ("ur5", {"viscous_friction": 2.0}),
                                           ("panda", {"armature": 0.1, "coulomb_friction": 0.3})])
def test_closed_form_mvc_is_where_the_admissible_interval_closes(robot, drives):
    problem = problem_from_mapping({"robot": {"name": robot, **drives}, "path": {"random": {"seed": 2}}})
    s = np.linspace(0.005, 0.995, 41)
    mvc = maximum_velocity_curve(problem.path_dynamics(s), problem.torque_limit)
    for si, top in zip(s, mvc):
        assert np.isfinite(top)
        # Independently of the closed form: just below it s̈ has room, just above it none.
        below = acceleration_bounds(problem, si, top * (1 - 1e-6))
        above = acceleration_bounds(problem, si, top * (1 + 1e-6))
        assert below[0] <= below[1] and above[0] > above[1]


def test_one_joint_without_gravity_has_no_mvc():
    problem = problem_from_mapping({"robot": {"name": "point_mass"}, "path": {"waypoints": [[-0.5], [0.5]]}})
    assert np.all(np.isinf(maximum_velocity_curve(problem.path_dynamics(np.linspace(0, 1, 5)), problem.torque_limit)))


@pytest.mark.parametrize("robot", ["planar_2r", "ur5", "panda"])
def test_chebyshev_dynamics_match_the_exact_ones(robot):
    problem = problem_from_mapping({"robot": {"name": robot, "viscous_friction": 0.5, "coulomb_friction": 0.2},
                                    "path": {"random": {"seed": 1}}})
    interpolated = ChebyshevDynamics(problem, np.linspace(0.0, 1.0, 5))
    exact = PointEvaluator(problem)
    rng = np.random.default_rng(0)
    for s in rng.uniform(0.0, 1.0, 50):
        a, b = interpolated(s), exact(s)
        for name, limit in (("acceleration", 1.0), ("speed_squared", 1.0), ("speed", 1.0), ("constant", 1.0)):
            scale = problem.torque_limit * limit
            assert np.max(np.abs(getattr(a, name) - getattr(b, name)) / scale) <= 1e-10
        assert np.array_equal(a.moving, b.moving)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_split_chebyshev_table_halves_only_the_hard_pieces(robot):
    problem = problem_from_mapping({"robot": {"name": robot}, "path": {"random": {"seed": 0}}})
    start = np.linspace(0.0, 1.0, 17)
    split = ChebyshevDynamics(problem, start, degree=16, split=True)
    raised = ChebyshevDynamics(problem, start, degree=16)
    assert split.degree == 16 and split.error <= 1e-12
    assert np.all(np.isin(start, split.breakpoints)) and np.all(np.diff(split.breakpoints) > 0.0)
    # Pieces are halved, never moved: every piece is a start piece cut into 2^k equal parts.
    halvings = np.log2((1.0 / 16.0) / np.diff(split.breakpoints))
    assert np.allclose(halvings, np.round(halvings), atol=1e-9) and np.all(np.round(halvings) >= 0)
    assert split.samples <= raised.samples
    exact = PointEvaluator(problem)
    for s in np.random.default_rng(1).uniform(0.0, 1.0, 40):
        a, b = split(s), exact(s)
        for name in ("acceleration", "speed_squared", "speed", "constant"):
            assert np.max(np.abs(getattr(a, name) - getattr(b, name)) / problem.torque_limit) <= 1e-10


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "viscous_friction": 0.5, "coulomb_friction": 0.2}, "path": {"random": {"seed": 3}}},
    {"robot": {"name": "planar_2r"}, "path": {"waypoints": [[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]]}},
], ids=["ur5", "panda-friction", "planar_2r-tangent"])
def test_screened_switch_function_has_the_exact_sign_on_the_grid(mapping):
    from toppbench.methods.phase_plane.integrator import CompiledIntegrator, IntegrationSettings
    from toppbench.methods.phase_plane.switching_points import MvcAnalysis

    problem = problem_from_mapping(mapping)
    integrator = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11))
    analysis = MvcAnalysis(problem, 2000, 1e-6, table=integrator.table)
    finite = np.isfinite(analysis.mvc)
    exact = np.full(analysis.s.size, np.nan)
    exact[finite] = analysis.switch_function(analysis.s[finite], mvc=analysis.mvc[finite])
    screened = analysis.screened_switch_function()
    assert np.array_equal(screened > 0.0, exact > 0.0) and np.array_equal(screened <= 0.0, exact <= 0.0)
    assert np.array_equal(np.isnan(screened), np.isnan(exact))


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_compiled_inertia_bisection_is_the_numpy_one_bitwise(robot):
    """PathTable.inertia_sign_bisection gives the brackets of bisection on the table's own rows."""
    from toppbench.methods.phase_plane.table import PathTable

    problem = problem_from_mapping({"robot": {"name": robot}, "path": {"random": {"seed": 4}}})
    table = PathTable.build(problem)
    s = np.linspace(0.0, 1.0, 801)
    inertia = table.row_coefficients(s).acceleration
    i, j = np.nonzero(inertia[:-1] * inertia[1:] < 0.0)
    assert i.size > 0
    low, high, sign = s[i].copy(), s[i + 1].copy(), np.sign(inertia[i, j])
    compiled = table.inertia_sign_bisection(low, high, j, sign > 0.0, 40)
    for _ in range(40):
        middle = (low + high) / 2.0
        same = np.sign(table.row_coefficients(middle).acceleration[np.arange(i.size), j]) == sign
        low, high = np.where(same, middle, low), np.where(same, high, middle)
    assert np.array_equal(compiled[0], low) and np.array_equal(compiled[1], high)
    assert np.all(compiled[1] - compiled[0] <= 2.0**-40 * np.diff(s)[0] + 4.0 * np.spacing(compiled[1]))


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "coulomb_friction": 0.3, "viscous_friction": 0.5, "velocity_limit": 1.0},
     "path": {"random": {"seed": 2}}},
], ids=["ur5", "panda-friction-velocity"])
def test_compiled_mvc_acceleration_is_the_numpy_one_bitwise(mapping):
    """PathTable.mvc_acceleration against mvc_acceleration on the table's own rows, on and off the MVC."""
    from toppbench.methods.phase_plane.mvc import mvc_acceleration
    from toppbench.methods.phase_plane.table import PathTable

    problem = problem_from_mapping(mapping)
    table = PathTable.build(problem)
    s = np.linspace(0.0, 1.0, 401)
    limit = problem.constraint_limit
    mvc = table.mvc(s, limit)
    for speed in (np.where(np.isfinite(mvc), mvc, 0.0), np.zeros_like(s), np.full_like(s, 0.7)):
        expected = mvc_acceleration(table.row_coefficients(s), limit, speed)
        assert np.array_equal(table.mvc_acceleration(s, limit, speed), expected)


@pytest.mark.parametrize("robot", ["ur5", "panda"])
def test_compiled_chebyshev_transforms_are_numpys_bitwise(robot):
    """The table build's transforms by the engine's kernel give the einsum's coefficients exactly."""
    problem = problem_from_mapping({"robot": {"name": robot}, "path": {"random": {"seed": 5}}})
    start = np.linspace(0.0, 1.0, 9)
    compiled = ChebyshevDynamics(problem, start, degree=16, split=True, compiled=True)
    numpy = ChebyshevDynamics(problem, start, degree=16, split=True)
    assert np.array_equal(compiled.coefficients, numpy.coefficients)
    assert np.array_equal(compiled.breakpoints, numpy.breakpoints) and compiled.error == numpy.error


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "coulomb_friction": 0.3, "viscous_friction": 0.5, "velocity_limit": 1.0,
               "acceleration_limit": 3.0}, "path": {"random": {"seed": 2}}},
    {"robot": {"name": "planar_2r"}, "path": {"waypoints": [[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]]}},
    {"robot": {"name": "ur5", "velocity_limit": 0.8},
     "path": {"waypoints": [[0.0] * 6, [0.5] * 6, [0.5] * 6, [1.0] * 6]}},
], ids=["ur5", "panda-friction-limits", "planar_2r-tangent", "ur5-stop-velocity"])
def test_compiled_mvc_is_the_numpy_one_bitwise(mapping):
    """The compiled MVC (pairs skipped where they cannot lower it, the previous point's pair as
    the first bound) against the vectorized closed form on the table's own rows, and on the
    switching function's off-grid points."""
    from toppbench.methods.phase_plane.table import PathTable

    problem = problem_from_mapping(mapping)
    table = PathTable.build(problem)
    limit = problem.constraint_limit
    s = np.linspace(0.0, 1.0, 3001)
    assert np.array_equal(table.mvc(s, limit), maximum_velocity_curve(table.row_coefficients(s), limit))
    # Δ = s̈_mvc/ṡ_mvc − (mvc(s + h) − mvc(s − h))/(2h) of kernels.switch_values, in its arithmetic
    # (the tightest upper bound at ṡ² = mvc²), with the MVC from the closed form.
    off = np.concatenate(([0.0], np.sort(np.random.default_rng(3).uniform(0.0, 1.0, 200)), [1.0]))
    step = 1e-7
    left, right = np.clip(off - step, 0.0, 1.0), np.clip(off + step, 0.0, 1.0)
    mvc_left, mvc_right, mvc = (maximum_velocity_curve(table.row_coefficients(x), limit) for x in (left, right, off))
    rows = table.row_coefficients(off)
    expected = []
    for i in range(off.size):
        a, b = rows.acceleration[i], mvc[i] * mvc[i]
        active = np.abs(a) > 1e-10 * max(np.max(np.abs(a)), 1e-300)
        row = (a * 0.0 + rows.speed_squared[i] * b + rows.speed[i] * np.sqrt(b) + rows.constant[i] + rows.moving[i])
        upper = np.min(np.where(active, (np.sign(a) * limit - row) / np.where(active, a, 1.0), np.inf))
        expected.append(upper / mvc[i] - (mvc_right[i] - mvc_left[i]) / max(right[i] - left[i], 1e-300))
    assert np.array_equal(table.switch_function(off, limit, step), expected, equal_nan=True)


def test_the_mvc_hint_never_changes_the_mvc():
    """kernels.mvc.mvc_at with every possible hint pair (and none) on random rows, some with a = 0,
    convex and concave pairs: always the vectorized closed form's value, bitwise (without the
    moving term e, which the two forms add to d in different orders)."""
    from toppbench.methods.phase_plane.kernels.mvc import mvc_at
    from toppbench.methods.phase_plane.rows import RowCoefficients

    rng = np.random.default_rng(7)
    rows = 5
    limit = rng.uniform(0.5, 2.0, rows)
    count = 400
    coefficients = rng.normal(size=(5, count, rows)) * rng.choice([1e-3, 1.0, 1e3], size=(5, count, 1))
    coefficients[0][rng.uniform(size=(count, rows)) < 0.2] = 0.0  # rows that bound ṡ only
    coefficients[3] *= 0.3  # mostly admissible at rest
    coefficients[4] = 0.0
    expected = maximum_velocity_curve(RowCoefficients(np.zeros(count), *coefficients), limit)
    assert np.isfinite(expected).sum() > count // 2 and (expected == 0.0).sum() > 0
    hints = [(-1, -1)] + [(j, k) for j in range(rows) for k in list(range(rows)) + [-1, -2]]
    values, active = np.empty((8, rows)), np.empty(rows, dtype=np.bool_)
    for i in range(count):
        point = np.zeros((6, rows))
        point[:5] = coefficients[:, i]
        for hint in hints:
            got = mvc_at(point, limit, values, active, np.array(hint, dtype=np.int64))
            assert got == expected[i] or (np.isnan(got) and np.isnan(expected[i])), (i, hint)


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "viscous_friction": 0.5, "coulomb_friction": 0.2, "velocity_limit": 1.0},
     "path": {"random": {"seed": 3}}},
    {"robot": {"name": "planar_2r"}, "path": {"waypoints": [[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]]}},
], ids=["ur5", "panda-friction-velocity", "planar_2r-tangent"])
@pytest.mark.parametrize("grid", [4, 97, 2000])  # 4: a grid of equal spacings, np.gradient's uniform form
def test_compiled_screened_switch_function_is_the_numpy_one_bitwise(mapping, grid):
    """kernels.screened_delta (Δ from the grid's MVC and which points need the exact Δ) against
    MvcAnalysis's NumPy form on the same table, and the screened Δ it gives."""
    from toppbench.methods.phase_plane.integrator import CompiledIntegrator, IntegrationSettings
    from toppbench.methods.phase_plane.switching_points import MvcAnalysis

    problem = problem_from_mapping(mapping)
    integrator = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11))
    analysis = MvcAnalysis(problem, grid, 1e-6, table=integrator.table)
    expected_delta, expected_exact = analysis._screened_grid(4.0)
    delta, exact = integrator.table.screened_switch_function(analysis.s, analysis.limit, analysis.mvc, 4.0)
    assert np.array_equal(delta, expected_delta, equal_nan=True) and np.array_equal(exact, expected_exact)
    assert 0 < exact.sum() < exact.size or grid == 4
    expected_delta[expected_exact] = analysis.switch_function(analysis.s[expected_exact],
                                                              mvc=analysis.mvc[expected_exact])
    assert np.array_equal(analysis.screened_switch_function(), expected_delta, equal_nan=True)


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "panda", "coulomb_friction": 0.3, "velocity_limit": 1.0}, "path": {"random": {"seed": 2}}},
], ids=["ur5", "panda-friction-velocity"])
def test_table_blocks_are_table_point_at_every_sample(mapping):
    """kernels.table_blocks (pieces walked to along increasing s, searched otherwise) against
    table_point at each sample (kernels.table_points), on a grid, shuffled, and beyond [0, 1]."""
    from toppbench.methods.phase_plane.kernels.table import table_blocks, table_points
    from toppbench.methods.phase_plane.table import PathTable

    table = PathTable.build(problem_from_mapping(mapping))
    arguments = (table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient,
                 table.rows, table.dof)
    grid = np.concatenate(([-0.1], np.linspace(0.0, 1.0, 1001), table.breakpoints, [1.1]))
    for s in (np.sort(grid), np.random.default_rng(1).permutation(grid)):
        blocks, points = table_blocks(*arguments, s), table_points(*arguments, s)
        assert np.array_equal(blocks[:5], points[:, :5].transpose(1, 0, 2))
        assert np.array_equal(blocks[5, :, : table.dof], points[:, 5, : table.dof])
