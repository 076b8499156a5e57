import numpy as np
import pytest

from toppbench.methods import PhaseProfile, Solution, Status


def test_time_law_is_exact_for_constant_acceleration():
    # s̈ = 2 from rest: ṡ² = 4 s, t(s) = sqrt(s), so s = 1 is reached at t = 1.
    s = np.linspace(0.0, 1.0, 5)
    law = PhaseProfile(s, 2.0 * np.sqrt(s)).time_law()
    assert law.duration == pytest.approx(1.0, rel=1e-15)
    assert np.allclose(law.knot_times, np.sqrt(s))
    assert np.allclose(law.path_acceleration, 2.0)
    t = np.linspace(0.0, 1.0, 9)
    s_t, sd_t, sdd_t = law.sample(t)
    assert np.allclose(s_t, t**2) and np.allclose(sd_t, 2 * t) and np.allclose(sdd_t, 2.0)


def test_uniform_times_include_both_ends():
    law = PhaseProfile(np.array([0.0, 1.0]), np.array([1.0, 1.0])).time_law()
    times = law.uniform_times(dt=0.3)
    assert times[0] == 0.0 and times[-1] == pytest.approx(1.0)
    assert np.all(np.diff(times) <= 0.3 + 1e-12)


@pytest.mark.parametrize(
    "s, sd, message",
    [
        ([0.0, 0.5, 0.4], [0.0, 1.0, 0.0], "strictly increasing"),
        ([0.0, 1.0], [0.0, -1.0], ">= 0"),
        ([0.0, 1.0], [0.0, np.nan], "finite"),
        ([0.0], [0.0], "K >= 2"),
    ],
)
def test_profile_rejects_bad_samples(s, sd, message):
    with pytest.raises(ValueError, match=message):
        PhaseProfile(np.array(s), np.array(sd))


def test_resting_interval_has_no_time_law():
    with pytest.raises(ValueError, match="at rest"):
        PhaseProfile(np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.0, 1.0])).time_law()


def test_solution_duration_follows_its_profile():
    profile = PhaseProfile(np.linspace(0.0, 1.0, 3), np.array([1.0, 1.0, 1.0]))
    assert Solution(Status.OK, profile=profile).duration == pytest.approx(1.0)
    assert Solution(Status.FAILED).duration is None
