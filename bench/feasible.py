"""Feasible duration: the smallest uniform slow-down of an answer's time law that the verifier accepts.

Slowing a time law by λ >= 1 (t → λ t) maps ṡ → ṡ/λ and s̈ → s̈/λ² at every path position. The
torques do not scale alike (gravity and Coulomb friction stay, viscous friction falls as 1/λ,
inertia as 1/λ²), so the slow-down is not computed from the violation: it is found by
bisection on λ, every trial judged by :func:`toppbench.verify.verify`. This puts a rejected grid
answer (its violation between gridpoints) and an exact one on one axis: the duration a user
could actually run.

The bisection assumes the verdict is monotone in λ, true sample by sample whenever the path is
statically feasible and friction is not viscous (each torque is then affine in 1/λ², so its
feasible set in 1/λ² is an interval holding 0); with viscous friction it is the usual case,
not a theorem, and the answer is then the smallest accepted λ the bisection met.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from toppbench.methods.solution import PhaseProfile, Profile, SmoothPhaseProfile
from toppbench.robots.problem import PathProblem
from toppbench.verify import DEFAULT_TOLERANCES, Tolerances, Verification, verify

MAX_SLOWDOWN = 1e3
"""The largest λ tried: an answer that needs more is called not feasible."""
SCALE_TOLERANCE = 1e-6
"""Bisection stops when the accepted and rejected λ are this close (relative)."""


class FeasibleOutcome(str, enum.Enum):
    """What the search found."""

    AS_IS = "as-is"
    """The verifier accepts the answer unchanged (λ = 1)."""
    SLOWED = "slowed"
    """Accepted after a slow-down 1 < λ <= MAX_SLOWDOWN."""
    NOT_FEASIBLE = "not-feasible"
    """No λ <= MAX_SLOWDOWN is accepted (boundary speed, a profile off the path, static infeasibility...)."""
    NO_PROFILE = "no-profile"
    """Nothing to slow down."""


@dataclass(frozen=True)
class FeasibleDuration:
    """The result of :func:`feasible_duration`.

    Parameters
    ----------
    outcome
        What was found.
    duration
        The verifier's duration of the slowed law (λ × the answer's duration); NaN unless the
        outcome is AS_IS or SLOWED.
    slowdown
        The accepted λ (NaN if none).
    message
        Why not, for NOT_FEASIBLE and NO_PROFILE (the verifier's reason at the largest λ tried).
    verifier_calls
        How many verdicts the search took.
    """

    outcome: FeasibleOutcome
    duration: float
    slowdown: float
    message: str
    verifier_calls: int

    @property
    def feasible(self) -> bool:
        return self.outcome in (FeasibleOutcome.AS_IS, FeasibleOutcome.SLOWED)


def slowed(profile: Profile, slowdown: float) -> Profile:
    """The same path motion ``slowdown`` times slower: ṡ/λ, s̈/λ² (shapes as ``profile``)."""
    if not (math.isfinite(slowdown) and slowdown > 0.0):
        raise ValueError(f"slowdown must be a finite number > 0, got {slowdown!r}")
    if isinstance(profile, SmoothPhaseProfile):
        return SmoothPhaseProfile(profile.s, profile.path_velocity / slowdown,
                                  profile.path_acceleration_start / slowdown**2,
                                  profile.path_acceleration_end / slowdown**2)
    if isinstance(profile, PhaseProfile):
        return PhaseProfile(profile.s, profile.path_velocity / slowdown)
    raise TypeError(f"unknown profile kind {type(profile).__name__}")


def feasible_duration(
    problem: PathProblem,
    profile: Profile | None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    max_slowdown: float = MAX_SLOWDOWN,
    scale_tolerance: float = SCALE_TOLERANCE,
    verdict: Verification | None = None,
) -> FeasibleDuration:
    """The smallest uniform slow-down of ``profile`` that the verifier accepts.

    Parameters
    ----------
    problem
        The path problem.
    profile
        The answer's phase profile (either kind), or None.
    tolerances
        The verifier's acceptance thresholds.
    max_slowdown
        The largest λ tried.
    scale_tolerance
        Relative width of the final bracket [accepted/(1 + tol), accepted].
    verdict
        The verifier's verdict on ``profile`` as it is, if already known (saves one call).
    """
    if profile is None:
        return FeasibleDuration(FeasibleOutcome.NO_PROFILE, math.nan, math.nan, "no profile", 0)
    calls = 0

    def judge(slowdown: float) -> Verification:
        nonlocal calls
        calls += 1
        return verify(problem, slowed(profile, slowdown) if slowdown != 1.0 else profile, tolerances)

    first = verdict if verdict is not None else judge(1.0)
    if first.success:
        return FeasibleDuration(FeasibleOutcome.AS_IS, first.duration, 1.0, "", calls)
    if not (math.isfinite(first.duration) and first.duration > 0.0):  # no time law: slowing cannot give one
        return FeasibleDuration(FeasibleOutcome.NOT_FEASIBLE, math.nan, math.nan,
                                f"no slow-down is accepted: {first.reason}", calls)
    # A first guess from the violation (exact for inertia-only torques), then doubling up to the cap.
    worst = max(first.max_torque_violation, first.max_velocity_violation, first.max_acceleration_violation)
    guess = math.sqrt(1.0 + worst) * (1.0 + 10.0 * scale_tolerance) if math.isfinite(worst) else 2.0
    high = min(max(guess, 1.0 + scale_tolerance), max_slowdown)
    low = 1.0
    accepted = judge(high)
    while not accepted.success and high < max_slowdown:
        low, high = high, min(2.0 * high, max_slowdown)
        accepted = judge(high)
    if not accepted.success:
        reason = accepted.reason or first.reason
        return FeasibleDuration(FeasibleOutcome.NOT_FEASIBLE, math.nan, math.nan,
                                f"no slow-down up to {max_slowdown:g}x is accepted: {reason}", calls)
    while high / low - 1.0 > scale_tolerance:
        middle = math.sqrt(low * high)
        trial = judge(middle)
        if trial.success:
            high, accepted = middle, trial
        else:
            low = middle
    return FeasibleDuration(FeasibleOutcome.SLOWED, accepted.duration, high, "", calls)


def relative_gap(duration: float, reference: float | None) -> float:
    """(T − T*)/T*, NaN without a reference or a finite duration."""
    if reference is None or not math.isfinite(reference) or reference <= 0.0 or not math.isfinite(duration):
        return math.nan
    return (duration - reference) / reference
