"""The compiled switching-point search of switching-robust (methods/phase_plane/kernels/singular.py) against
the Python forms it replaces: scipy's brentq, and MvcAnalysis's exact-rows steps run on the rows
of the same table (bitwise: the answers may not move)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from oracle_search import PythonMvcAnalysis
from toppbench.methods.phase_plane.kernels import singular as sk
from toppbench.methods.phase_plane.switching_points import MvcAnalysis
from toppbench.methods.phase_plane.table import PathTable
from toppbench.problem_file import problem_from_mapping


def drive(function, a, b, xtol, rtol, maxiter=sk.BRENT_MAXITER_DEFAULT):
    """singular_kernels' Brent's method driven from Python: (outcome, x, the points evaluated)."""
    state = np.empty(sk.BRENT_STATE_SIZE)
    points = [a, b]
    code, x = sk.brent_begin(state, a, b, function(a), function(b), xtol, rtol, maxiter)
    while code == sk.BRENT_CONTINUE:
        points.append(x)
        code, x = sk.brent_next(state, function(x))
    return code, x, points


def recorded_brentq(function, a, b, xtol, rtol, maxiter=sk.BRENT_MAXITER_DEFAULT):
    """scipy's brentq: (root or the exception's type, the points evaluated)."""
    points = []

    def recorded(x):
        points.append(x)
        return function(x)
    try:
        return brentq(recorded, a, b, xtol=xtol, rtol=rtol, maxiter=maxiter), points
    except (ValueError, RuntimeError) as error:
        return type(error), points


@pytest.mark.parametrize(("xtol", "rtol"), [(1e-15, sk.BRENT_RTOL_DEFAULT), (1e-13, sk.BRENT_RTOL_DEFAULT),
                                            (1e-18, 1e-15), (2e-12, sk.BRENT_RTOL_DEFAULT)])
def test_brent_takes_scipys_iterates_bitwise(xtol, rtol):
    """Every point evaluated and the root are brentq's, bit for bit: secant, inverse quadratic
    and bisection steps all occur on these functions (a cubic root takes many bisections)."""
    rng = np.random.default_rng(11)
    families = [
        lambda c, r: lambda x: math.tanh(3.0 * (x - r)) + c * (x - r) ** 3,
        lambda c, r: lambda x: (x - r) * (1.0 + c * c) + c * math.sin(5.0 * x) * (x - r) ** 2,
        lambda c, r: lambda x: math.exp(c * x) - math.exp(c * r) + 1e-3 * (x - r),
        lambda c, r: lambda x: (x - r) ** 3 * (1.0 + c * c),
    ]
    outcomes = {sk.BRENT_CONVERGED: 0, sk.BRENT_MAXITER: 0, sk.BRENT_SIGN: 0}
    for _ in range(150):
        for family in families:
            function = family(rng.normal(), rng.uniform(-1.0, 1.0))
            expected, expected_points = recorded_brentq(function, -1.5, 1.5, xtol, rtol)
            code, x, points = drive(function, -1.5, 1.5, xtol, rtol)
            assert points == expected_points
            if expected is RuntimeError:
                assert code == sk.BRENT_MAXITER
            elif expected is ValueError:  # the ends have the same sign
                assert code == sk.BRENT_SIGN
            else:
                assert code == sk.BRENT_CONVERGED and x == expected
            outcomes[code] += 1
    assert outcomes[sk.BRENT_CONVERGED] >= 300


def test_brent_fails_where_brentq_raises_and_raise_for_raises_the_same():
    square = lambda x: x * x - 2.0  # noqa: E731
    # No sign change between the ends.
    assert recorded_brentq(square, 2.0, 3.0, 1e-15, sk.BRENT_RTOL_DEFAULT)[0] is ValueError
    assert drive(square, 2.0, 3.0, 1e-15, sk.BRENT_RTOL_DEFAULT)[0] == sk.BRENT_SIGN
    # A NaN value at an iterate.
    holed = lambda x: math.nan if 1.0 < x < 1.9 else square(x)  # noqa: E731
    assert recorded_brentq(holed, 0.0, 2.0, 1e-15, sk.BRENT_RTOL_DEFAULT)[0] is ValueError
    assert drive(holed, 0.0, 2.0, 1e-15, sk.BRENT_RTOL_DEFAULT)[0] == sk.BRENT_NAN
    # Too few iterations: the same points, then failure.
    expected, expected_points = recorded_brentq(square, 0.0, 2.0, 1e-15, sk.BRENT_RTOL_DEFAULT, maxiter=3)
    code, _, points = drive(square, 0.0, 2.0, 1e-15, sk.BRENT_RTOL_DEFAULT, maxiter=3)
    assert expected is RuntimeError and code == sk.BRENT_MAXITER and points == expected_points
    # A zero at an end is that end.
    for a, b in ((0.0, 1.0), (-1.0, 0.0)):
        assert recorded_brentq(lambda x: x, a, b, 1e-15, sk.BRENT_RTOL_DEFAULT)[0] == 0.0
        assert drive(lambda x: x, a, b, 1e-15, sk.BRENT_RTOL_DEFAULT)[:2] == (sk.BRENT_CONVERGED, 0.0)
    for code, error in ((sk.BRENT_SIGN, ValueError), (sk.BRENT_NAN, ValueError), (sk.BRENT_MAXITER, RuntimeError)):
        with pytest.raises(error):
            sk.raise_for(code, "test")
    sk.raise_for(sk.BRENT_CONVERGED, "test")


def sweep_problem(robot: str, seed: int):
    """The rigid sweep's entry ``{robot}-s{seed}`` (results/sweeps/sweep-ur5-panda-500.toml)."""
    return problem_from_mapping({"robot": {"name": robot},
                                 "path": {"random": {"seed": seed, "waypoints": 5, "range_fraction": 0.5}}},
                                ".", default_name=f"{robot}-s{seed}")


def analyses(problem):
    """MvcAnalysis on the problem's table, compiled, and its NumPy/SciPy form (the oracle's
    search, :class:`oracle_search.PythonMvcAnalysis`) run on the same table's rows and MVC."""
    table = PathTable.build(problem)
    compiled = MvcAnalysis(problem, 2000, 1e-6, table=table)
    python = PythonMvcAnalysis(problem, 2000, 1e-6, rows=table.row_coefficients,
                               mvc=lambda s: table.mvc(s, problem.constraint_limit))
    return table, compiled, python


def sign_change_intervals(table, s):
    """The grid intervals [s_k, s_k+1] where some m_j changes sign, with those joints."""
    inertia = table.row_coefficients(s).acceleration
    changes = np.sign(inertia[:-1]) != np.sign(inertia[1:])
    return [(s[k], s[k + 1], [int(j) for j in np.flatnonzero(changes[k])]) for k in np.flatnonzero(changes.any(axis=1))]


@pytest.mark.parametrize(("robot", "seed"), [("ur5", 0), ("ur5", 201), ("panda", 70)])
def test_singular_search_on_the_table_is_the_python_form_bitwise(robot, seed):
    """s* of every zero of an m_j on the grid (brentq on table.acceleration_coefficient_at), the
    joints kept as singular, and each singular point (ṡ*, starts, bridge) are the Python form's."""
    table, compiled, python = analyses(sweep_problem(robot, seed))
    intervals = sign_change_intervals(table, compiled.s)
    assert intervals
    points = 0
    for a, b, joints in intervals:
        for j in joints:
            expected = brentq(table.acceleration_coefficient_at(j), a, b, xtol=1e-15)
            code, root = sk.column_root(table.breakpoints, table.mid, table.half, table.coefficients, j, a, b,
                                        1e-15, sk.BRENT_RTOL_DEFAULT, sk.BRENT_MAXITER_DEFAULT)
            assert code == sk.BRENT_CONVERGED and root == expected
        kept = compiled.singular_joints(a, b)
        assert kept == python.singular_joints(a, b)
        # Off the grid (found by its own compiled call, not with the grid's intervals) too.
        wider = a - (b - a) / 3.0
        assert compiled.singular_joints(wider, b) == python.singular_joints(wider, b)
        for j in joints:
            point, expected = compiled.singular_point(j, a, b), python.singular_point(j, a, b)
            assert (point is None) == (expected is None)
            if point is None:
                continue
            points += 1
            assert point == expected  # s, ṡ, kind, both starts
            for name in ("s", "b", "slope_start", "slope_end"):
                assert np.array_equal(getattr(point.bridge, name), getattr(expected.bridge, name))
    assert points >= 3


@pytest.mark.parametrize(("robot", "seed"), [("ur5", 0), ("panda", 70)])
def test_zero_of_the_switch_function_is_brentq_on_the_table_bitwise(robot, seed):
    table, compiled, python = analyses(sweep_problem(robot, seed))
    s = compiled.s
    delta = table.switch_function(s, compiled.limit, 1e-7)
    turns = np.flatnonzero((delta[:-1] > 0.0) & (delta[1:] < 0.0))
    assert turns.size
    function = table.switch_function_at(compiled.limit, 1e-7)
    roots = [compiled._switch_root(s[k], s[k + 1]) for k in turns]
    assert roots == [brentq(function, s[k], s[k + 1], xtol=1e-13) for k in turns]
    # Δ turning across points (as the hidden singular points are judged), in one compiled call.
    x = np.concatenate((roots, s[:50]))
    margin = 2e-6
    turned = sk.switch_turns(*compiled._compiled_table, 1e-7, x, margin)
    assert list(turned) == [function(value - margin) > 0.0 >= function(value + margin) for value in x]
    assert turned.any() and not turned.all()
    # Where Δ keeps its sign both raise brentq's ValueError.
    same = int(np.flatnonzero((delta[:-1] > 0.0) & (delta[1:] > 0.0))[0])
    for analysis in (compiled, python):
        with pytest.raises(ValueError):
            analysis._switch_root(s[same], s[same + 1])
