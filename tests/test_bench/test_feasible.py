"""Feasible duration: the bisection on the slow-down against profiles with closed-form torques."""

import math

import numpy as np
import pytest

from toppbench.feasible import FeasibleOutcome, feasible_duration, relative_gap, slowed
from toppbench.methods import PhaseProfile, SmoothPhaseProfile
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.verify import Tolerances, verify

MASS, FORCE, LENGTH = 2.0, 10.0, 1.0
ACCELERATION = FORCE / (MASS * LENGTH)
OPTIMUM = 2 * math.sqrt(MASS * LENGTH / FORCE)


@pytest.fixture(scope="module")
def point_mass_problem():
    robot = with_drives("point_mass", load_model("point_mass"))
    return PathProblem("pm", robot, SplinePath(np.array([[-0.5], [0.5]])))


def bang_bang(speed: float = 1.0) -> PhaseProfile:
    s = np.linspace(0.0, 1.0, 3)
    return PhaseProfile(s, speed * np.sqrt(2 * ACCELERATION * np.minimum(s, 1 - s)))


def smooth_bang_bang(speed: float = 1.0) -> SmoothPhaseProfile:
    s = np.linspace(0.0, 1.0, 3)
    sdd = speed**2 * ACCELERATION * np.array([1.0, -1.0])
    return SmoothPhaseProfile(s, speed * np.sqrt(2 * ACCELERATION * np.minimum(s, 1 - s)), sdd, sdd)


@pytest.mark.parametrize("make", [bang_bang, smooth_bang_bang])
@pytest.mark.parametrize("violation_tolerance", [1e-3, 1e-10])
def test_a_too_fast_bang_bang_is_slowed_back_to_the_optimum(point_mass_problem, make, violation_tolerance):
    # 5 % too fast: the force is 1.05² × the limit, so the smallest accepted slow-down is
    # 1.05 / sqrt(1 + tolerance) (force ∝ 1/λ² for a point mass without gravity).
    tolerances = Tolerances(torque_violation=violation_tolerance)
    result = feasible_duration(point_mass_problem, make(1.05), tolerances, scale_tolerance=1e-7)
    expected = 1.05 / math.sqrt(1.0 + violation_tolerance)
    assert result.outcome is FeasibleOutcome.SLOWED and result.feasible
    assert expected <= result.slowdown <= expected * (1 + 1e-7) * (1 + 1e-12)
    assert result.duration == pytest.approx(result.slowdown * OPTIMUM / 1.05, rel=1e-9)
    # It is the smallest: a hair less slow-down is rejected.
    assert not verify(point_mass_problem, slowed(make(1.05), result.slowdown / (1 + 2e-7)), tolerances).success
    assert result.verifier_calls < 40


def test_an_accepted_answer_is_its_own_feasible_duration(point_mass_problem):
    result = feasible_duration(point_mass_problem, bang_bang())
    assert result.outcome is FeasibleOutcome.AS_IS
    assert result.duration == pytest.approx(OPTIMUM, rel=1e-12) and result.slowdown == 1.0
    assert result.verifier_calls == 1
    given = verify(point_mass_problem, bang_bang())
    assert feasible_duration(point_mass_problem, bang_bang(), verdict=given).verifier_calls == 0


def test_slowed_profiles_keep_the_path_and_scale_the_duration():
    for make in (bang_bang, smooth_bang_bang):
        slow = slowed(make(), 3.0)
        assert type(slow) is type(make())
        np.testing.assert_array_equal(slow.s, make().s)
        assert slow.time_law().duration == pytest.approx(3.0 * OPTIMUM, rel=1e-12)
    with pytest.raises(ValueError, match="slowdown"):
        slowed(bang_bang(), 0.0)


def test_answers_no_slow_down_can_fix_say_so(point_mass_problem):
    s = np.linspace(0.0, 1.0, 5)
    moving_at_the_end = PhaseProfile(s, np.array([0.0, 1.0, 1.0, 1.0, 0.5]))  # ends at 0.5, prescribed 0
    result = feasible_duration(point_mass_problem, moving_at_the_end, max_slowdown=10.0)
    # Slowing reduces the end speed error 0.5/λ but never below 1e-6 within λ <= 10.
    assert result.outcome is FeasibleOutcome.NOT_FEASIBLE and not result.feasible
    assert math.isnan(result.duration) and "boundary speed error" in result.message
    assert "no slow-down up to 10x" in result.message
    off_the_path = PhaseProfile(np.array([0.0, 0.5, 1.1]), np.array([0.0, 1.0, 0.0]))
    result = feasible_duration(point_mass_problem, off_the_path)
    assert result.outcome is FeasibleOutcome.NOT_FEASIBLE and "leaves s in [0, 1]" in result.message
    at_rest = PhaseProfile(np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.0, 0.0]))  # never leaves s = 0
    result = feasible_duration(point_mass_problem, at_rest)
    assert result.outcome is FeasibleOutcome.NOT_FEASIBLE and "no time law" in result.message
    assert result.verifier_calls == 1
    none = feasible_duration(point_mass_problem, None)
    assert none.outcome is FeasibleOutcome.NO_PROFILE and none.verifier_calls == 0


def test_relative_gap():
    assert relative_gap(1.1, 1.0) == pytest.approx(0.1)
    assert math.isnan(relative_gap(1.1, None)) and math.isnan(relative_gap(math.nan, 1.0))
