"""The independent verifier: judges a method's profile by recomputed joint torques.

It never takes a method's word. From the profile it builds the time law (constant s̈ between
knots, or the high-order law of a smooth profile), samples it uniformly in time, maps (s, ṡ, s̈) to (q, q̇, q̈) through the path, and
recomputes the torques with :meth:`toppbench.robots.robot.Robot.inverse_dynamics` — Pinocchio's RNEA on
the joint trajectory, not the path-projected coefficients any method uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toppbench.methods.solution import Profile, Solution, TimeLaw
from toppbench.robots.problem import PathProblem


@dataclass(frozen=True)
class Tolerances:
    """What the verifier accepts.

    Parameters
    ----------
    torque_violation
        Largest accepted ``max(0, max_j (|τ_j| − τmax_j) / τmax_j)``; the same relative
        tolerance applies to joint velocity and acceleration limits where the robot has them.
    boundary_speed
        Largest accepted |ṡ − prescribed| at s = 0 and at s = 1.
    path_coverage
        How far the profile's first and last s may be from 0 and 1.
    """

    torque_violation: float = 1e-3
    boundary_speed: float = 1e-6
    path_coverage: float = 1e-9


DEFAULT_TOLERANCES = Tolerances()


@dataclass(frozen=True)
class Verification:
    """The verifier's measurements and verdict for one solution."""

    success: bool
    reason: str
    duration: float
    max_torque_violation: float
    boundary_error: float
    inside_path: bool
    samples: int
    max_velocity_violation: float = 0.0
    """Like the torque violation, for |q̇_j| against the velocity limits (0 without limits)."""
    max_acceleration_violation: float = 0.0
    """Like the torque violation, for |q̈_j| against the acceleration limits (0 without limits)."""


@dataclass(frozen=True)
class JointTrajectory:
    """A time law mapped to joint space; arrays of shape (M,) or (M, n)."""

    t: np.ndarray
    s: np.ndarray
    path_velocity: np.ndarray
    path_acceleration: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray


def joint_trajectory(problem: PathProblem, law: TimeLaw, times: np.ndarray) -> JointTrajectory:
    """Sample ``law`` at ``times`` and recompute torques by inverse dynamics."""
    s, sd, sdd = law.sample(times)
    path = problem.path
    tangent = path.dq_ds(s)
    q = path.q(s)
    dq = tangent * sd[:, None]
    ddq = tangent * sdd[:, None] + path.d2q_ds2(s) * (sd**2)[:, None]
    # ṡ >= 0, so a joint at rest is about to move (or has just moved) along sign(dq/ds):
    # that one-sided limit fixes the sign of its Coulomb friction.
    tau = problem.robot.inverse_dynamics(q, dq, ddq, motion_direction=np.sign(tangent))
    return JointTrajectory(np.asarray(times, dtype=float), s, sd, sdd, q, dq, ddq, tau)


def sample_count(duration: float, min_samples: int = 4000, max_step: float = 1e-3) -> int:
    """The finer of ``max_step`` seconds and ``min_samples`` samples."""
    return max(min_samples, int(math.ceil(duration / max_step)) + 1)


def _failure(reason: str, duration: float = math.nan) -> Verification:
    return Verification(False, reason, duration, math.nan, math.nan, False, 0)


def verify(
    problem: PathProblem,
    solution: Solution | Profile | None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    min_samples: int = 4000,
    max_step: float = 1e-3,
) -> Verification:
    """Measure a solution against the problem; ignore the method's own status.

    Parameters
    ----------
    problem
        The path problem.
    solution
        A method's solution (its ``profile`` is judged) or a bare profile.
    tolerances
        Named acceptance thresholds.
    min_samples, max_step
        Sampling in time: the finer of ``max_step`` seconds and ``min_samples`` samples.
    """
    profile = solution.profile if isinstance(solution, Solution) else solution
    if profile is None:
        return _failure("no profile")
    try:
        law = profile.time_law()
    except ValueError as error:
        return _failure(f"no time law: {error}")
    duration = law.duration
    if not math.isfinite(duration) or duration <= 0.0:
        return _failure(f"duration is {duration}", duration)
    s = profile.s
    inside = bool(s[0] >= -tolerances.path_coverage and s[-1] <= 1.0 + tolerances.path_coverage)
    covers = bool(abs(s[0]) <= tolerances.path_coverage and abs(s[-1] - 1.0) <= tolerances.path_coverage)
    boundary_error = float(
        max(
            abs(profile.path_velocity[0] - problem.start_path_speed),
            abs(profile.path_velocity[-1] - problem.end_path_speed),
        )
    )
    count = sample_count(duration, min_samples, max_step)
    trajectory = joint_trajectory(problem, law, law.uniform_times(count=count))
    def relative_violation(values: np.ndarray, limit: np.ndarray | None) -> float:
        if limit is None:
            return 0.0
        return float(max(0.0, np.max((np.abs(values) - limit) / limit)))

    violation = relative_violation(trajectory.tau, problem.torque_limit)
    velocity_violation = relative_violation(trajectory.dq, problem.robot.velocity_limit)
    acceleration_violation = relative_violation(trajectory.ddq, problem.robot.acceleration_limit)
    reasons = []
    if not inside:
        reasons.append(f"profile leaves s in [0, 1] (s from {s[0]:.3g} to {s[-1]:.3g})")
    elif not covers:
        reasons.append(f"profile does not cover s in [0, 1] (s from {s[0]:.6g} to {s[-1]:.6g})")
    if boundary_error > tolerances.boundary_speed:
        reasons.append(f"boundary speed error {boundary_error:.3g} > {tolerances.boundary_speed:g}")
    for label, value in (("torque", violation), ("velocity", velocity_violation), ("acceleration", acceleration_violation)):
        if value > tolerances.torque_violation:
            reasons.append(f"{label} violation {value:.3g} > {tolerances.torque_violation:g}")
    return Verification(
        success=not reasons,
        reason="; ".join(reasons),
        duration=duration,
        max_torque_violation=violation,
        boundary_error=boundary_error,
        inside_path=inside,
        samples=count,
        max_velocity_violation=velocity_violation,
        max_acceleration_violation=acceleration_violation,
    )
