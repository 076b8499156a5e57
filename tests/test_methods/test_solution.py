import numpy as np
import pytest

from toppbench.methods import PhaseProfile, SmoothPhaseProfile, Solution, Status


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


# --- the high-order profile (SmoothPhaseProfile, HermiteTimeLaw) ---------------------------------


def _smooth(s, b, db_ds):
    """A SmoothPhaseProfile with ṡ² = b(s) and s̈ = b'(s)/2 at the knots."""
    return SmoothPhaseProfile.from_knots(s, np.sqrt(b(s)), 0.5 * db_ds(s))


def test_hermite_time_law_of_a_motion_that_never_stops():
    # ṡ² = 1 + s²: t(s) = asinh(s), so s(t) = sinh(t), ṡ = cosh(t), s̈ = sinh(t) cosh(t) / ... = s.
    s = np.linspace(0.0, 1.0, 6)
    law = _smooth(s, lambda x: 1.0 + x**2, lambda x: 2.0 * x).time_law()
    assert abs(law.duration - np.arcsinh(1.0)) <= 1e-10
    assert np.max(np.abs(law.knot_times - np.arcsinh(s))) <= 1e-10
    t = np.linspace(0.0, law.duration, 101)
    s_t, sd_t, sdd_t = law.sample(t)
    assert np.max(np.abs(s_t - np.sinh(t))) <= 1e-10
    assert np.max(np.abs(sd_t - np.cosh(t))) <= 1e-10
    assert np.max(np.abs(sdd_t - np.sinh(t))) <= 1e-10


def test_hermite_time_law_rest_to_rest():
    # ṡ² = s (1 − s): t(s) = 2 asin(sqrt(s)), s(t) = sin²(t/2), duration π; both ends at rest.
    s = np.linspace(0.0, 1.0, 4)
    law = _smooth(s, lambda x: x * (1.0 - x), lambda x: 1.0 - 2.0 * x).time_law()
    assert abs(law.duration - np.pi) <= 1e-10
    t = np.linspace(0.0, np.pi, 201)
    s_t, sd_t, sdd_t = law.sample(t)
    assert np.max(np.abs(s_t - np.sin(t / 2) ** 2)) <= 1e-10
    assert np.max(np.abs(sd_t - 0.5 * np.sin(t))) <= 1e-10
    assert np.max(np.abs(sdd_t - 0.5 * np.cos(t))) <= 1e-10
    assert s_t[0] == 0.0 and s_t[-1] == 1.0


def test_hermite_time_law_converges_at_fourth_order():
    # ṡ² = exp(s) is not a cubic: the interpolant's error falls like h⁴.
    exact = 2.0 * (1.0 - np.exp(-0.5))
    errors = []
    for knots in (5, 10, 20, 40):
        s = np.linspace(0.0, 1.0, knots)
        errors.append(abs(_smooth(s, np.exp, np.exp).time_law().duration - exact))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.5), orders


def test_hermite_time_law_keeps_an_acceleration_jump():
    # Bang-bang from rest to rest: s̈ = +2 then −2, switching at s = 1/2 (t = 1/2 each half).
    s = np.array([0.0, 0.5, 1.0])
    profile = SmoothPhaseProfile(s, np.array([0.0, np.sqrt(2.0), 0.0]), np.array([2.0, -2.0]), np.array([2.0, -2.0]))
    law = profile.time_law()
    assert abs(law.duration - np.sqrt(2.0)) <= 1e-12
    _, _, sdd = law.sample(np.array([0.1, 0.7, law.duration / 2 - 1e-9, law.duration / 2 + 1e-9, 1.3]))
    assert np.allclose(sdd, [2.0, 2.0, 2.0, -2.0, -2.0])


def test_compiled_half_times_match_the_numpy_oracle():
    """The compiled quadrature of the half intervals against its NumPy form, rest ends included."""
    rng = np.random.default_rng(3)
    s = np.sort(np.concatenate(([0.0, 1.0], rng.uniform(0.0, 1.0, 60))))
    b = lambda x: x * (1.0 - x) * (2.0 + np.sin(7.0 * x))  # noqa: E731  at rest at both ends
    db = lambda x: (1.0 - 2.0 * x) * (2.0 + np.sin(7.0 * x)) + 7.0 * x * (1.0 - x) * np.cos(7.0 * x)  # noqa: E731
    law = _smooth(s, b, db).time_law()
    k = np.arange(s.size - 1)
    for half in (0, 1):
        for fraction in (1.0, 0.3, 0.0):
            v = law._extent[half] * fraction
            compiled, oracle = law._half_time(half, k, v), law._half_time_numpy(half, k, v)
            assert np.all(np.isfinite(compiled))
            assert np.max(np.abs(compiled - oracle) / np.maximum(np.abs(oracle), 1e-300)) <= 1e-14


def test_hermite_time_law_rejects_a_motion_that_never_leaves_rest():
    s = np.array([0.0, 1.0])
    with pytest.raises(ValueError, match="at rest"):
        SmoothPhaseProfile(s, np.array([0.0, 1.0]), np.array([0.0]), np.array([0.5])).time_law()
    with pytest.raises(ValueError, match="not positive"):
        # ṡ² dips below zero inside: b = 1 at both ends with slopes −10 and +10.
        SmoothPhaseProfile(s, np.array([1.0, 1.0]), np.array([-5.0]), np.array([5.0])).time_law()


def test_constant_and_smooth_profiles_agree_as_knots_are_refined():
    # The same motion, ṡ² = 1 + s²: the constant-s̈ duration converges to the smooth one (2nd order).
    smooth = _smooth(np.linspace(0.0, 1.0, 11), lambda x: 1.0 + x**2, lambda x: 2.0 * x).time_law().duration
    gaps = [abs(PhaseProfile(np.linspace(0, 1, n), np.sqrt(1 + np.linspace(0, 1, n) ** 2)).time_law().duration - smooth)
            for n in (11, 101, 1001)]
    assert gaps[2] < gaps[1] < gaps[0] and gaps[2] <= 1e-6


def test_the_compiled_hermite_set_up_is_its_numpy_form_bitwise():
    """HermiteTimeLaw's set-up (kernels.hermite_time_law_setup) against its NumPy form on
    profiles with rest ends, graded and plain halves, s̈ jumps, and a solve's profile; the same
    error where a rest point cannot be left."""
    from toppbench.methods import MethodOptions, get_method
    from toppbench.methods.time_law import HermiteTimeLaw
    from toppbench.problem_file import problem_from_mapping

    rng = np.random.default_rng(11)
    s = np.sort(np.concatenate(([0.0, 1.0], rng.uniform(0.0, 1.0, 300))))
    profiles = [_smooth(s, lambda x: x * (1.0 - x), lambda x: 1.0 - 2.0 * x),
                _smooth(s, lambda x: 1.0 + x**2, lambda x: 2.0 * x),
                SmoothPhaseProfile(s, rng.uniform(0.1, 2.0, s.size), rng.normal(size=s.size - 1),
                                   rng.normal(size=s.size - 1))]
    problem = problem_from_mapping({"robot": {"name": "ur5"}, "path": {"random": {"seed": 0}}})
    profiles.append(get_method("switching-robust").solve(problem, MethodOptions()).profile)
    names = ("interval_length", "coefficients", "_alpha", "_beta", "_extent")
    for profile in profiles:
        law = HermiteTimeLaw(profile)
        h, coefficients, alpha, beta, extent, left, right = HermiteTimeLaw._setup_numpy(profile)
        for name, expected in zip(names, (h, coefficients, alpha, beta, extent)):
            assert np.array_equal(getattr(law, name), expected), name
        assert np.array_equal(law.knot_times, np.concatenate(([0.0], np.cumsum(left + right))))
        assert np.any(alpha != 0.0) or profile is not profiles[0]  # the rest ends are graded halves
    stuck = SmoothPhaseProfile(np.array([0.0, 0.5, 1.0]), np.array([1.0, 0.0, 1.0]), np.array([-1.0, -1.0]),
                               np.array([-1.0, 1.0]))
    with pytest.raises(ValueError) as compiled:
        HermiteTimeLaw(stuck)
    with pytest.raises(ValueError) as numpy:
        HermiteTimeLaw._setup_numpy(stuck)
    assert str(compiled.value) == str(numpy.value)
