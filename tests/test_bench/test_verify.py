"""The verifier against profiles whose torques are known in closed form."""

import numpy as np
import pytest

from toppbench.methods import PhaseProfile, SmoothPhaseProfile, Solution, Status
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import Tolerances, verify

MASS, FORCE, LENGTH = 2.0, 10.0, 1.0


@pytest.fixture
def point_mass_problem():
    robot = with_drives("point_mass", load_model("point_mass"))
    return PathProblem("pm", robot, SplinePath(np.array([[-0.5], [0.5]])))


def bang_bang(scale: float = 1.0, knots: int = 3) -> PhaseProfile:
    """The closed-form optimum: ṡ² = 2 a s up to s = 1/2, then 2 a (1 - s); a = F / (m L)."""
    s = np.linspace(0.0, 1.0, knots)
    accel = FORCE / (MASS * LENGTH)
    return PhaseProfile(s, scale * np.sqrt(2 * accel * np.minimum(s, 1 - s)))


def test_accepts_the_closed_form_optimum(point_mass_problem):
    verdict = verify(point_mass_problem, Solution(Status.OK, profile=bang_bang()))
    assert verdict.success, verdict.reason
    assert verdict.max_torque_violation < 1e-9
    assert verdict.duration == pytest.approx(2 * np.sqrt(MASS * LENGTH / FORCE), rel=1e-12)
    assert verdict.boundary_error == 0.0 and verdict.samples == 4000 + 3 and not verdict.samples_capped


def test_reports_the_real_violation_of_a_too_fast_profile(point_mass_problem):
    # 5 % more speed everywhere means 1.05² times the acceleration, so 10.25 % over the limit.
    verdict = verify(point_mass_problem, bang_bang(scale=1.05))
    assert not verdict.success
    assert verdict.max_torque_violation == pytest.approx(1.05**2 - 1, rel=1e-9)
    assert "torque violation 0.103 > 0.001" in verdict.reason


def test_ignores_the_methods_status(point_mass_problem):
    """A method claiming failure with a good profile is still verified; a claimed ok with none is not."""
    assert verify(point_mass_problem, Solution(Status.FAILED, profile=bang_bang())).success
    verdict = verify(point_mass_problem, Solution(Status.OK))
    assert not verdict.success and verdict.reason == "no profile"


def test_boundary_speed_and_coverage_are_checked(point_mass_problem):
    s = np.linspace(0.0, 1.0, 5)
    moving_at_the_end = PhaseProfile(s, np.full(5, 0.5))
    verdict = verify(point_mass_problem, moving_at_the_end)
    assert not verdict.success and verdict.boundary_error == pytest.approx(0.5)
    short = PhaseProfile(np.array([0.0, 0.5, 0.9]), np.array([0.0, 1.0, 0.0]))
    assert "does not cover" in verify(point_mass_problem, short).reason
    assert "leaves s in [0, 1]" in verify(point_mass_problem,
                                          PhaseProfile(np.array([0.0, 1.1]), np.array([1.0, 0.0]))).reason


def test_tolerance_is_named_and_used(point_mass_problem):
    profile = bang_bang(scale=1.0004)  # 0.08 % over the limit
    assert verify(point_mass_problem, profile).success
    assert not verify(point_mass_problem, profile, Tolerances(torque_violation=1e-4)).success


def test_samples_every_millisecond_on_long_motions(point_mass_problem):
    slow = PhaseProfile(np.linspace(0.0, 1.0, 3), np.array([0.05, 0.05, 0.05]))  # 20 s
    verdict = verify(point_mass_problem, Solution(Status.OK, profile=slow), Tolerances(boundary_speed=1.0))
    assert verdict.samples == 20001 + 3 and not verdict.samples_capped


def test_violation_between_knots_is_caught():
    """Torques are recomputed between the profile's knots, where a coarse profile cuts corners."""
    robot = with_drives("pendulum", load_model("pendulum"))
    # A straight path symmetric about the horizontal, where gravity torque peaks mid-interval.
    q0, q1 = 0.6, np.pi - 0.6
    problem = PathProblem("p", robot, SplinePath(np.array([[q0], [q1]])))
    gravity_knot = robot.gravity(np.array([q0]))[0]
    gravity_peak = robot.gravity(np.array([np.pi / 2]))[0]
    inertia = (1.0 * 0.5**2 / 3) * (q1 - q0)  # rod about its end, times dq/ds
    # One interval of constant s̈ whose torque is exactly at the limit at both knots.
    accel = (np.sign(gravity_peak) * 8.0 - gravity_knot) / inertia
    start = 3.0
    profile = PhaseProfile(np.array([0.0, 1.0]), np.sqrt([start**2, start**2 + 2 * accel]))
    verdict = verify(problem, profile, Tolerances(boundary_speed=np.inf))
    expected = (abs(inertia * accel + gravity_peak) - 8.0) / 8.0
    assert expected > 0.1
    assert verdict.max_torque_violation == pytest.approx(expected, rel=1e-5)


def test_judges_a_smooth_profile_like_a_constant_acceleration_one(point_mass_problem):
    # The pendulum-free point mass under gravity-free bang-bang: the same motion written as a
    # SmoothPhaseProfile (s̈ one-sided at the switch) and as constant-s̈ knots agree exactly.
    accel = FORCE / (MASS * LENGTH)
    smooth = SmoothPhaseProfile(np.array([0.0, 0.5, 1.0]), np.sqrt([0.0, accel, 0.0]),
                                np.array([accel, -accel]), np.array([accel, -accel]))
    for profile in (smooth, bang_bang()):
        verdict = verify(point_mass_problem, profile)
        assert verdict.success, verdict.reason
        assert verdict.duration == pytest.approx(2 * np.sqrt(MASS * LENGTH / FORCE), rel=1e-12)
        assert verdict.max_torque_violation <= 1e-12


def test_smooth_profile_violation_converges_to_the_constant_acceleration_ones():
    # A pendulum swing whose ṡ² is a smooth non-polynomial profile: constant-s̈ knots of the same
    # ṡ converge (first order in the violation) to the smooth profile's verdict.
    robot = with_drives("pendulum", load_model("pendulum"))
    problem = PathProblem("swing", robot, SplinePath(np.array([[-1.0], [1.0]])))
    # Fast enough to exceed the 8 N·m limit by ~16 %, so the violation is a measured number.
    b = lambda s: 40.0 * np.sin(np.pi * s) ** 2 + 0.1  # noqa: E731
    db = lambda s: 40.0 * np.pi * np.sin(2 * np.pi * s)  # noqa: E731
    s = np.linspace(0.0, 1.0, 2001)
    smooth = verify(problem, SmoothPhaseProfile.from_knots(s, np.sqrt(b(s)), 0.5 * db(s)))
    gaps = []
    for knots in (101, 1001, 10001):
        dense = np.linspace(0.0, 1.0, knots)
        coarse = verify(problem, PhaseProfile(dense, np.sqrt(b(dense))))
        assert coarse.duration == pytest.approx(smooth.duration, rel=100.0 / knots**2)
        gaps.append(abs(coarse.max_torque_violation - smooth.max_torque_violation))
    assert smooth.max_torque_violation > 0.1
    assert gaps[0] / gaps[1] > 5.0 and gaps[1] / gaps[2] > 5.0


def test_non_finite_torques_are_a_failure(point_mass_problem):
    """ṡ ≈ 1e155 overflows ṡ²: NaN accelerations and torques must fail, not read as zero violation."""
    import toy_methods  # noqa: F401  (registers test-overflow)
    from toppbench.methods.base import MethodOptions, get_method

    solution = get_method("test-overflow").solve(point_mass_problem, MethodOptions())
    verdict = verify(point_mass_problem, solution)
    assert not verdict.success
    assert "is not finite" in verdict.reason
    assert np.isnan(verdict.max_torque_violation)  # not the 0 that max(0, nan) gave
    assert verdict.boundary_error == 0.0  # the boundaries are right: only the finiteness check catches it


def test_a_very_long_motion_is_judged_on_capped_samples_plus_every_knot(point_mass_problem):
    # 18.3 s at 1 ms would be 18335 samples; cap at 1000. A 2e-5 s spike between two knots has
    # s̈ = 550 (force 1100 N against 10 N): uniform samples 18 ms apart miss it, its knot does not.
    s = np.array([0.0, 0.5, 0.5 + 1e-6, 1.0])
    spike = PhaseProfile(s, np.array([0.05, 0.05, 0.06, 0.06]))
    verdict = verify(point_mass_problem, spike, Tolerances(boundary_speed=np.inf), max_samples=1000)
    assert verdict.samples_capped and verdict.samples == 1000 + s.size
    assert not verdict.success and verdict.max_torque_violation == pytest.approx(110 - 1, rel=1e-3)


def test_every_knot_is_judged_even_when_the_samples_are_not_capped(point_mass_problem):
    # The same spike with a 1 s uniform step (19 samples, not capped): only its knot can catch it.
    s = np.array([0.0, 0.5, 0.5 + 1e-6, 1.0])
    spike = PhaseProfile(s, np.array([0.05, 0.05, 0.06, 0.06]))
    verdict = verify(point_mass_problem, spike, Tolerances(boundary_speed=np.inf), min_samples=10, max_step=1.0)
    assert not verdict.samples_capped and verdict.samples == 20 + s.size  # ceil(18.33 / 1) + 1 uniform
    assert not verdict.success and verdict.max_torque_violation == pytest.approx(110 - 1, rel=1e-3)
