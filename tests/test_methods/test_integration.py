"""The compiled phase-plane engine against the SciPy oracle (the previous implementation)."""

import numpy as np
import pytest

from oracle_solves import solve_switching, solve_switching_robust
from reference import gantry_model
from toppbench.methods import MethodOptions, Status, get_method
from toppbench.methods.phase_plane.integrator import warm_up
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import verify

ORACLE = MethodOptions(extra={"max_profile_knots": 4_000_000})


def problems():
    gantry = with_drives("gantry", gantry_model(2.0, 1.0, (40.0, 5.0)))
    return {
        "point_mass": PathProblem("pm", with_drives("point_mass", load_model("point_mass"), armature=[0.5]),
                                  SplinePath(np.array([[-0.6], [0.4]]))),
        "pendulum": PathProblem("pendulum", with_drives("pendulum", load_model("pendulum")),
                                SplinePath(np.array([[-1.2], [1.0]]))),
        "gantry": PathProblem("gantry", gantry, SplinePath(np.array([[0.0, 0.0], [0.5, 0.5]]))),
        "viscous": PathProblem("viscous", with_drives("pendulum", load_model("pendulum"), armature=[0.05],
                                                      viscous_friction=[1.5]), SplinePath(np.array([[-1.0], [0.8]]))),
        # The lift goes up and back down while the slide keeps moving: Coulomb kinks on both branches.
        "coulomb": PathProblem("coulomb", with_drives("gantry", gantry_model(2.0, 1.0, (40.0, 5.0)),
                                                      coulomb_friction=[0.5, 0.3]),
                               SplinePath(np.array([[0.0, 0.0], [0.2, 0.4], [0.0, 0.8]]))),
    }


@pytest.mark.parametrize("name", sorted(problems()))
def test_compiled_engine_matches_the_oracle(name):
    problem = problems()[name]
    method = get_method("switching")
    compiled, oracle = method.solve(problem, MethodOptions()), solve_switching(problem, ORACLE)
    assert compiled.details["engine"] == "compiled" and oracle.details["engine"] == "numpy"
    assert compiled.status is Status.OK and oracle.status is Status.OK, (compiled.message, oracle.message)
    kinds = [w["kind"] for w in compiled.details["forward_switches"] + compiled.details["backward_switches"]]
    assert kinds == [w["kind"] for w in oracle.details["forward_switches"] + oracle.details["backward_switches"]]
    if name == "coulomb":
        assert "coulomb" in kinds
    point, reference = compiled.details["switching_point"], oracle.details["switching_point"]
    assert point["s"] == pytest.approx(reference["s"], abs=1e-10)
    assert point["path_velocity"] == pytest.approx(reference["path_velocity"], rel=1e-10)
    # The profile's duration to 1e-10; the engine's own time state leaves rest with one first-order
    # step, which next to viscous friction (ṡ ~ sqrt(s) - c s) costs a few 1e-10.
    assert compiled.duration == pytest.approx(oracle.details["integrated_duration"], rel=1e-10)
    assert compiled.details["integrated_duration"] == pytest.approx(oracle.details["integrated_duration"], rel=1e-9)
    verdict = verify(problem, compiled)
    assert verdict.success and verdict.max_torque_violation <= 1e-7
    assert compiled.profile.s.size <= 20_000  # thousands of knots, not a million


def test_warm_up_reports_the_compile_time():
    first = warm_up()
    assert first >= 0.0
    assert get_method("switching").warm_up() >= 0.0


@pytest.mark.parametrize("mapping", [
    {"robot": {"name": "planar_2r"}, "path": {"waypoints": [[-1.0, 0.0], [0.0, 2.0], [1.0, 0.0]]}},
    {"robot": {"name": "planar_2r"}, "path": {"random": {"seed": 0}}},
    {"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}},
], ids=["mvc-tangent", "singular", "ur5"])
def test_compiled_switching_robust_matches_the_oracle(mapping):
    from toppbench.problem_file import problem_from_mapping

    problem = problem_from_mapping(mapping)
    method = get_method("switching-robust")
    compiled, oracle = method.solve(problem, MethodOptions()), solve_switching_robust(problem, ORACLE)
    assert compiled.status is Status.OK and oracle.status is Status.OK, (compiled.message, oracle.message)
    points = [(p["s"], p["kind"]) for p in compiled.details["switching_points"]]
    expected = [(p["s"], p["kind"]) for p in oracle.details["switching_points"]]
    assert [k for _, k in points] == [k for _, k in expected]
    assert np.allclose([s for s, _ in points], [s for s, _ in expected], rtol=0.0, atol=1e-10)
    # Integrated durations leave out the same steps across singular points; the profiles bridge them.
    assert compiled.details["integrated_duration"] == pytest.approx(oracle.details["integrated_duration"], rel=1e-9)
    assert compiled.duration == pytest.approx(oracle.duration, rel=1e-9)
    verdict = verify(problem, compiled)
    # The oracle's constant-s̈ profile reaches 7e-6 ... 2e-5 here.
    assert verdict.success and verdict.max_torque_violation <= 1e-6, verdict.max_torque_violation
    assert compiled.profile.s.size <= 20_000


@pytest.mark.parametrize("tolerance", [1e-8, 1e-7])
def test_profile_tolerance_bounds_the_hermite_error_between_knots(tolerance):
    from toppbench.methods.phase_plane.integrator import FORWARD, CompiledIntegrator, IntegrationSettings
    from toppbench.problem_file import problem_from_mapping

    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}})
    settings = IntegrationSettings(rtol=1e-10, atol=1e-11, profile_tolerance=tolerance)
    integrator = CompiledIntegrator(problem, settings)
    branch = integrator.branch((0.0, 0.0), FORWARD)
    curve, limit = branch.curve, problem.constraint_limit
    # Where a cubic's slope error peaks: x = h (1/2 ± 1/(2√3)) into each interval.
    width = np.diff(curve.s)
    inside = np.concatenate([curve.s[:-1] + width * (0.5 + side / (2.0 * np.sqrt(3.0))) for side in (-1.0, 1.0)])
    rows, signs = np.tile(branch.rows, 2), np.tile(branch.signs, 2)
    b, hermite_accel = curve.b_at(inside), curve.slope_at(inside) / 2.0
    errors = []
    for s, b_s, accel, row, sign in zip(inside, b, hermite_accel, rows, signs):
        point = integrator.table.point(s)  # a, b, c, d, e of every row
        exact = (sign * limit[row] - (point[1, row] * b_s + point[2, row] * np.sqrt(b_s) + point[3, row]
                                      + point[4, row])) / point[0, row]
        errors.append(abs(point[0, row] * (accel - exact)) / limit[row])
    # The determining row held between knots to the tolerance (an estimate: a factor 3 of slack).
    assert max(errors) <= 3.0 * tolerance
    assert curve.s.size <= 20_000


@pytest.mark.parametrize("name", ["coulomb", "gantry"])
def test_table_row_triple_is_table_row_bitwise(name):
    """The integrator's stages evaluate their row three points at a time; each must be the very
    table_row value (the branches may not move by a bit), on breakpoints and between them."""
    from toppbench.methods.phase_plane.kernels.settings import path_table_arrays
    from toppbench.methods.phase_plane.kernels.table import row_at, row_at_three
    from toppbench.methods.phase_plane.table import PathTable

    table = PathTable.build(problems()[name])
    tab = path_table_arrays(table)
    rng = np.random.default_rng(7)
    s = np.concatenate([rng.uniform(0.0, 1.0, 60), table.breakpoints, [0.0, 1.0]])
    point = np.zeros((6, table.rows))
    for row in range(table.rows):
        for first in range(0, s.size - 2, 3):
            values = row_at_three(tab, s[first], s[first + 1], s[first + 2], row)
            for i in range(3):
                row_at(tab, s[first + i], row, point)
                expected = [point[0, row], point[1, row], point[2, row], point[3, row], point[4, row],
                            point[5, row] if row < table.dof else 0.0]
                assert list(values[6 * i:6 * i + 6]) == expected


def test_the_determining_rows_of_a_branch_are_read_off_every_interval_in_the_window():
    """CompiledBranch.determining (which looks only at the intervals that can reach into the
    window) against the runs of the row and sign over every interval's overlap with it."""
    from toppbench.methods.phase_plane.integrator import BACKWARD, FORWARD, CompiledIntegrator, IntegrationSettings
    from toppbench.problem_file import problem_from_mapping

    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}})
    integrator = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11))
    names = problem.constraint_names
    rng = np.random.default_rng(5)
    for branch in (integrator.branch((0.0, 0.0), FORWARD), integrator.branch((1.0, 0.0), BACKWARD)):
        s = branch.curve.s
        windows = [(s[0], s[-1]), (s[3], s[3]), (s[-1], 2.0), (-1.0, s[0]), (s[2], s[7])]
        windows += [tuple(np.sort(rng.uniform(s[0] - 0.01, s[-1] + 0.01, 2))) for _ in range(20)]
        for s_from, s_to in windows:
            low, high = np.maximum(s[:-1], s_from), np.minimum(s[1:], s_to)
            expected = []
            for k in np.flatnonzero(high > low):
                run = (names[int(branch.rows[k])], int(branch.rows[k]), float(branch.signs[k]))
                if expected and tuple(expected[-1][2:]) == run:
                    expected[-1][1] = float(high[k])
                else:
                    expected.append([float(low[k]), float(high[k]), *run])
            got = [[r["s_from"], r["s_to"], r["joint"], r["joint_index"], r["sign"]] for r in
                   branch.determining(names, s_from, s_to)]
            assert got == expected, (s_from, s_to)
            assert len(got) > 0 or s_to <= s[0] or s_from >= s[-1] or s_from == s_to


def test_a_cut_curve_keeps_the_slopes_of_the_intervals_its_middles_lie_in():
    """KnotCurve.cut (the knots' own intervals taken as slices where the middles lie in them)
    against the interval of every middle found by search, on random windows of a branch's
    curve, with knots an ulp apart and windows ending on knots."""
    from toppbench.methods.phase_plane.integrator import FORWARD, CompiledIntegrator, IntegrationSettings, KnotCurve
    from toppbench.problem_file import problem_from_mapping

    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}})
    curve = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11)).branch((0.0, 0.0), FORWARD).curve
    s = curve.s.copy()
    s[5] = np.nextafter(s[4], 1.0)  # two knots an ulp apart
    curve = KnotCurve(s, curve.b, curve.slope_start, curve.slope_end)
    rng = np.random.default_rng(2)
    windows = [(s[0], s[-1]), (s[4], s[5]), (s[3], s[9]), (0.5 * (s[4] + s[5]), s[20]), (-1.0, 2.0)]
    windows += [tuple(np.sort(rng.uniform(s[0], s[-1], 2))) for _ in range(30)]
    for s_from, s_to in windows:
        cut = curve.cut(s_from, s_to)
        middle = 0.5 * (cut.s[:-1] + cut.s[1:])
        k = np.clip(np.searchsorted(s, middle, side="right") - 1, 0, s.size - 2)
        start, end = curve.slope_start[k], curve.slope_end[k]
        if cut.s[0] != s[k[0]]:
            start[0] = curve.slope_at(cut.s[0])[0]
        if cut.s[-1] != s[k[-1] + 1]:
            end[-1] = curve.slope_at(cut.s[-1])[0]
        assert np.array_equal(cut.slope_start, start) and np.array_equal(cut.slope_end, end), (s_from, s_to)
        assert np.array_equal(cut.b[1:-1], curve.b[(s > cut.s[0]) & (s < cut.s[-1])])
def test_knot_arrays_grow_without_changing_the_branch():
    """A branch's knot arrays start at KNOT_CAPACITY and double: a branch cut off by max_knots
    past that capacity is, knot for knot, the start of the same branch without the cut."""
    from toppbench.methods.phase_plane.integrator import FORWARD, CompiledIntegrator, IntegrationSettings
    from toppbench.methods.phase_plane.kernels.branch import KNOT_CAPACITY

    problem = problems()["pendulum"]
    # Short steps make a long branch (the cap on the step, not the tolerances, sets its knots).
    whole = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11, max_step=1e-4))
    branch = whole.branch((0.0, 0.0), FORWARD)
    assert branch.curve.s.size > 3 * KNOT_CAPACITY
    cap = 2 * KNOT_CAPACITY + 100
    cut = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11, max_step=1e-4, max_knots=cap),
                             table=whole.table).branch((0.0, 0.0), FORWARD)
    assert cut.stop is not None and cut.stop.kind == "knots"
    k = cut.curve.s.size
    assert cap - 2 <= k < cap
    for name in ("s", "b"):
        assert np.array_equal(getattr(cut.curve, name), getattr(branch.curve, name)[:k])
    assert np.array_equal(cut.curve.slope_start, branch.curve.slope_start[:k - 1])


def test_middle_knots_on_a_closed_form():
    """A unit mass pushed by a constant force from rest: b = ṡ² = 2 a s exactly, t = sqrt(2 s / a).
    Every knot (the middle ones from the step's continuous extension) is on it to round-off."""
    from toppbench.methods.phase_plane.integrator import FORWARD, CompiledIntegrator, IntegrationSettings

    problem = problems()["point_mass"]
    integrator = CompiledIntegrator(problem, IntegrationSettings(rtol=1e-10, atol=1e-11))
    branch = integrator.branch((0.0, 0.0), FORWARD)
    s, b = branch.curve.s, branch.curve.b
    # s̈ at the start from the table (the path is a straight line: dq/ds constant, a the same everywhere).
    acceleration = 0.5 * branch.curve.slope_start[0]
    assert acceleration > 0.0 and s.size > 10
    np.testing.assert_allclose(b, 2.0 * acceleration * s, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(branch.curve.slope_start, 2.0 * acceleration, rtol=1e-12)
    np.testing.assert_allclose(branch.curve.slope_end, 2.0 * acceleration, rtol=1e-12)


def _kernel_signatures() -> dict:
    import importlib

    import numba

    from toppbench.methods.compilation import KERNEL_MODULES

    modules = [importlib.import_module(name) for name in KERNEL_MODULES]
    return {f"{module.__name__}.{name}": set(getattr(module, name).signatures)
            for module in modules for name in dir(module)
            if isinstance(getattr(module, name), numba.core.registry.CPUDispatcher)}


@pytest.mark.parametrize("name", ["coulomb", "viscous"])
def test_warm_up_compiles_every_version_a_solve_calls(name):
    """numba compiles one version of a kernel per read-only flag and memory order of its
    arguments; a version first met inside a solve would be compiled inside a case's timed setup or
    solve. After warm_up, solving (a catalog arm, and a problem with friction) adds none."""
    from toppbench.problem_file import problem_from_mapping

    warm_up()
    before = _kernel_signatures()
    arm = problem_from_mapping({"robot": {"name": "ur5", "velocity_limit": "urdf"}, "path": {"random": {"seed": 3}}})
    for problem in (arm, problems()[name]):
        for method in ("switching-robust", "switching"):
            get_method(method).solve(problem, MethodOptions())
    after = _kernel_signatures()
    assert {kernel: after[kernel] - before.get(kernel, set()) for kernel in after
            if after[kernel] - before.get(kernel, set())} == {}


@pytest.mark.parametrize("direction", [1, -1], ids=["forward", "backward"])
@pytest.mark.parametrize("landing", ["on", "before", "after"])
def test_the_oracle_passes_a_coulomb_kink_wherever_its_root_lands(direction, landing):
    """The lift of the coulomb problem reverses at s = 0.5, where its dq/ds is exactly 0.0. SciPy
    locates the friction kink to round-off: exactly on it (this CPU), an ulp before it, or one
    after. Each next segment starts there and must not find the same zero again at its start
    (before the fix, segments of no length up to max_segments: the issue's 'more than 500
    segments' on CPUs without AVX-512)."""
    from toppbench.methods.phase_plane.integrator import EventKind, IntegrationSettings
    from toppbench.methods.phase_plane.oracle import PhaseIntegrator

    problem = problems()["coulomb"]
    kink, origin = 0.5, (0.0 if direction == 1 else 1.0)
    assert problem.path.dq_ds(np.array([kink]))[0, 0] == 0.0
    # The state is the distance from the branch's origin: the nearest of its doubles either side
    # of the kink where dq/ds has a sign (it is 0.0 on a few doubles next to it).
    tangent = lambda s: problem.path.dq_ds(np.array([s]))[0, 0]  # noqa: E731

    def nearest_signed(side):
        distance = direction * (kink - origin)
        for _ in range(20):
            distance = np.nextafter(distance, side)
            if tangent(origin + direction * distance) != 0.0:
                return origin + direction * distance
        raise AssertionError("no signed dq/ds within 20 ulps")

    before, after = nearest_signed(-1.0), nearest_signed(2.0)
    target = {"on": kink, "before": before, "after": after}[landing]
    assert np.sign(tangent(before)) == -np.sign(tangent(after))  # either side of the zero

    class LandingAt(PhaseIntegrator):
        def _segment(self, branch, *args, **kwargs):
            solution, t_event, y_event, label = super()._segment(branch, *args, **kwargs)
            if label[0] == "coulomb" and label[1] == 0:
                y_event = y_event.copy()
                y_event[0] = branch.to_distance(target)
                assert branch.to_s(y_event[0]) == target
            return solution, t_event, y_event, label

    integrator = LandingAt(problem, IntegrationSettings(rtol=1e-11, atol=1e-12, max_segments=20))
    branch = integrator.branch((origin, 0.0), direction)
    assert branch.stop is None or branch.stop.kind == "mvc", branch.stop
    kinks = [event for event in branch.events if event.kind is EventKind.COULOMB]
    assert len(kinks) == 1 and kinks[0].s == target, branch.events
    assert all(seg.t_end > seg.t_start for seg in branch.segments)  # every segment makes progress
    assert direction * (branch.end_s - kink) > 0.1  # well past the kink
