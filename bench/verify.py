"""The independent verifier: judges a method's profile by recomputed joint torques.

It never takes a method's word. From the profile it builds the time law (constant s̈ between knots,
or the high-order law of a smooth profile), samples it uniformly in time, maps (s, ṡ, s̈) to (q, q̇, q̈)
through the path, and recomputes the torques with :meth:`toppbench.robots.robot.Robot.inverse_dynamics` —
Pinocchio's RNEA on the joint trajectory, not the path-projected coefficients any method uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toppbench.methods.delivered import DeliveredTrajectory
from toppbench.methods.solution import ACCEPTED_VIOLATION, PhaseProfile, Profile, SmoothPhaseProfile, Solution
from toppbench.methods.time_law import TimeLaw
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

    torque_violation: float = ACCEPTED_VIOLATION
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
    samples_capped: bool = False
    """The motion was too long for ``max_step``: judged on ``max_samples`` uniform samples (plus every knot)."""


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


MAX_UNIFORM_SAMPLES = 1_000_000
"""At most this many uniform samples in time; a longer motion is judged on these plus every profile knot."""

CHUNK = 65_536
"""Samples mapped to joint space at once: the verifier's memory does not grow with the sample count."""


def sample_count(duration: float, min_samples: int = 4000, max_step: float = 1e-3,
                 max_samples: int = MAX_UNIFORM_SAMPLES) -> int:
    """The finer of ``max_step`` seconds and ``min_samples`` samples, but at most ``max_samples``."""
    wanted = duration / max_step + 1
    if not math.isfinite(wanted) or wanted > max_samples:
        return max_samples
    return min(max(min_samples, int(math.ceil(wanted))), max_samples)


def own_profile(profile: object) -> Profile:
    """A fresh profile of one of the two kinds, built from copies of ``profile``'s arrays.

    What the verifier judges is then its own: its own time law (a subclass's or a look-alike's
    ``time_law`` is never called), arrays nobody else holds (a method cannot change them after
    they were judged), checked now by the constructor (not when the method built its profile:
    a method can make its arrays writable again and change them).

    Raises
    ------
    ValueError
        One line: not a profile of either kind, or arrays that no profile can have.
    """
    kinds = ((SmoothPhaseProfile, ("s", "path_velocity", "path_acceleration_start", "path_acceleration_end")),
             (PhaseProfile, ("s", "path_velocity")))
    for kind, fields in kinds:
        if isinstance(profile, kind):
            arrays = []
            for name in fields:
                value = getattr(profile, name)
                if not isinstance(value, np.ndarray) or value.dtype.kind not in "fiu":
                    raise ValueError(f"profile.{name}: expected an array of numbers, got {type(value).__name__}")
                arrays.append(np.array(value, dtype=float))
            return kind(*arrays)
    raise ValueError(f"profile: expected a PhaseProfile or SmoothPhaseProfile, got {type(profile).__name__}")


def knot_faults(profile: Profile) -> list[str]:
    """What is wrong with the knots themselves, measured here: s strictly increasing, ṡ finite
    and >= 0 at every knot (whether s covers [0, 1] is judged with the tolerances). Empty when
    nothing is."""
    s, sd = np.asarray(profile.s, dtype=float), np.asarray(profile.path_velocity, dtype=float)
    faults = []
    if s.ndim != 1 or sd.shape != s.shape or s.size < 2:
        return [f"profile has s of shape {s.shape} and path_velocity of shape {sd.shape}, expected (K,), K >= 2"]
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(sd))):
        return ["profile knots are not finite"]
    step = np.diff(s)
    if np.any(step <= 0.0):
        k = int(np.argmax(step <= 0.0))
        faults.append(f"profile s is not strictly increasing (s[{k}] = {s[k]:.6g}, s[{k + 1}] = {s[k + 1]:.6g})")
    if np.any(sd < 0.0):
        k = int(np.argmax(sd < 0.0))
        faults.append(f"profile path speed is negative at s[{k}] = {s[k]:.6g} ({sd[k]:.6g})")
    return faults


def _failure(reason: str, duration: float = math.nan) -> Verification:
    return Verification(False, reason, duration, math.nan, math.nan, False, 0)


class _Measures:
    """Largest relative violations and the first non-finite quantity, accumulated chunk by chunk."""

    QUANTITIES = {"s": "s", "path_velocity": "ṡ", "path_acceleration": "s̈", "q": "q", "dq": "q̇", "ddq": "q̈",
                  "tau": "torque"}

    def __init__(self, problem: PathProblem, path_coverage: float) -> None:
        self.path_coverage = path_coverage
        robot = problem.robot
        self.limits = {"torque": (problem.torque_limit, "tau"), "velocity": (robot.velocity_limit, "dq"),
                       "acceleration": (robot.acceleration_limit, "ddq")}
        self.violation = {label: 0.0 for label in self.limits}
        self.non_finite = ""
        self.motion_fault = ""

    def add(self, trajectory: JointTrajectory) -> None:
        s, sd = trajectory.s, trajectory.path_velocity
        # The motion itself, as sampled: forward along the path (ṡ >= 0, s never decreasing
        # in time beyond round-off) and on it (s in [0, 1]); q is the path's own q(s) at every
        # sample. The tolerance is the path coverage's: a law's inversion may step back by ulps.
        backwards = (sd < 0.0) | (s < -self.path_coverage) | (s > 1.0 + self.path_coverage)
        backwards[1:] |= np.diff(s) < -self.path_coverage
        if np.any(backwards) and not self.motion_fault:
            i = int(np.argmax(backwards))
            self.motion_fault = (f"the motion leaves the path or runs backwards at t={trajectory.t[i]:.6g} "
                                 f"(s={s[i]:.6g}, ṡ={sd[i]:.6g})")
        for name, label in self.QUANTITIES.items():
            values = getattr(trajectory, name)
            bad = ~np.isfinite(values)
            if np.any(bad) and not self.non_finite:
                i = int(np.argmax(bad.reshape(values.shape[0], -1).any(axis=1)))
                self.non_finite = f"{label} is not finite at t={trajectory.t[i]:.6g} (s={trajectory.s[i]:.6g})"
        for label, (limit, name) in self.limits.items():
            if limit is not None:
                values = getattr(trajectory, name)
                relative = (np.abs(values) - limit) / limit
                # A NaN must never read as "no violation" (max(0, nan) is 0): over non-finite
                # values the violation is NaN, and stays NaN (max(nan, x) is nan).
                worst = float(np.max(relative)) if np.all(np.isfinite(relative)) else math.nan
                self.violation[label] = max(self.violation[label], worst) if math.isfinite(worst) else math.nan


def verify(
    problem: PathProblem,
    solution: Solution | Profile | None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    min_samples: int = 4000,
    max_step: float = 1e-3,
    max_samples: int = MAX_UNIFORM_SAMPLES,
) -> Verification:
    """Measure a solution against the problem; ignore the method's own status.

    Every measured quantity (duration, boundary error, violations, and s, ṡ, s̈, q, q̇, q̈, τ at
    every sample) must be finite for success; a non-finite one is a failure naming it.

    Parameters
    ----------
    problem
        The path problem.
    solution
        A method's solution (its ``profile`` is judged) or a bare profile.
    tolerances
        Named acceptance thresholds.
    min_samples, max_step, max_samples
        Sampling in time: the finer of ``max_step`` seconds and ``min_samples`` samples, at most
        ``max_samples`` of them (``samples_capped`` says the step was coarsened); every knot of
        the profile is judged too, and ``samples`` counts both.
    """
    profile = solution.profile if isinstance(solution, Solution) else solution
    if profile is None:
        return _failure("no profile")
    try:
        profile = own_profile(profile)
    except ValueError as error:
        return _failure(str(error))
    faults = knot_faults(profile)
    if faults:
        return _failure("; ".join(faults))
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow shows up as a non-finite s̈ below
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
    count = sample_count(duration, min_samples, max_step, max_samples)
    capped = count < duration / max_step + 1
    measures = _Measures(problem, tolerances.path_coverage)
    # Every knot is judged too: an interval shorter than the uniform step (a spike of s̈ that
    # uniform samples would step over) is then still judged at its start.
    times = (law.uniform_times(count=count), law.knot_times)
    count += int(law.knot_times.size)
    with np.errstate(over="ignore", invalid="ignore"):  # overflow is reported as a non-finite quantity
        for block in times:
            for first in range(0, block.size, CHUNK):
                measures.add(joint_trajectory(problem, law, block[first:first + CHUNK]))
    violation = measures.violation["torque"]
    velocity_violation = measures.violation["velocity"]
    acceleration_violation = measures.violation["acceleration"]
    reasons = []
    if measures.non_finite:
        reasons.append(measures.non_finite)
    if measures.motion_fault:
        reasons.append(measures.motion_fault)
    if not math.isfinite(boundary_error):
        reasons.append(f"boundary error is {boundary_error}")
    if not inside:
        reasons.append(f"profile leaves s in [0, 1] (s from {s[0]:.3g} to {s[-1]:.3g})")
    elif not covers:
        reasons.append(f"profile does not cover s in [0, 1] (s from {s[0]:.6g} to {s[-1]:.6g})")
    if boundary_error > tolerances.boundary_speed:
        reasons.append(f"boundary speed error {boundary_error:.3g} > {tolerances.boundary_speed:g}")
    for label, value in (("torque", violation), ("velocity", velocity_violation),
                         ("acceleration", acceleration_violation)):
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
        samples_capped=capped,
    )


@dataclass(frozen=True)
class DeliveredVerification:
    """The verifier's measurements of a library's own joint trajectory (``Solution.delivered``)."""

    success: bool
    reason: str
    duration: float
    max_torque_violation: float
    max_velocity_violation: float
    max_acceleration_violation: float
    boundary_error: float
    """Largest of |q − q(s)| and |q̇ − q'(s) ṡ| at t = 0 (s = 0) and t = duration (s = 1)."""
    samples: int


def _worst(values: np.ndarray, limit: np.ndarray | None) -> float:
    """max_j (|v_j| − limit_j) / limit_j over the samples; NaN over non-finite values, 0 without a limit."""
    if limit is None:
        return 0.0
    relative = (np.abs(values) - limit) / limit
    return float(np.max(relative)) if np.all(np.isfinite(relative)) else math.nan


def verify_delivered(problem: PathProblem, delivered: DeliveredTrajectory, tolerances: Tolerances = DEFAULT_TOLERANCES,
                     min_samples: int = 4000, max_step: float = 1e-3,
                     max_samples: int = MAX_UNIFORM_SAMPLES) -> DeliveredVerification:
    """Judge what a library hands its user: its q(t), q̇(t), q̈(t) on [0, its duration].

    The same limits and tolerances as :func:`verify`, on the same uniform time sampling, with the
    torques recomputed from the library's own q, q̇, q̈ (Coulomb friction by the sign of q̇). The
    ends must be the path's: q(0) = q(s=0), q(T) = q(s=1), and q̇ there the path tangent times
    the prescribed path speed, within ``tolerances.boundary_speed``. A library's error while
    building or sampling its trajectory is a failure naming it, never an exception.
    """
    label = delivered.library
    try:
        duration = delivered.duration
        if not math.isfinite(duration) or duration <= 0.0:
            return DeliveredVerification(False, f"{label}: duration is {duration}", duration, math.nan, math.nan,
                                         math.nan, math.nan, 0)
        count = sample_count(duration, min_samples, max_step, max_samples)
        robot, path = problem.robot, problem.path
        worst = {"torque": 0.0, "velocity": 0.0, "acceleration": 0.0}
        non_finite = ""
        times = np.linspace(0.0, duration, count)
        with np.errstate(over="ignore", invalid="ignore"):
            for first in range(0, count, CHUNK):
                t = times[first:first + CHUNK]
                q, dq, ddq = delivered.sample(t)
                tau = robot.inverse_dynamics(q, dq, ddq)
                for name, values in (("q", q), ("q̇", dq), ("q̈", ddq), ("torque", tau)):
                    bad = ~np.all(np.isfinite(values), axis=1)
                    if np.any(bad) and not non_finite:
                        non_finite = f"{name} is not finite at t={t[int(np.argmax(bad))]:.6g}"
                for name, values, limit in (("torque", tau, problem.torque_limit),
                                            ("velocity", dq, robot.velocity_limit),
                                            ("acceleration", ddq, robot.acceleration_limit)):
                    value = _worst(values, limit)
                    worst[name] = max(worst[name], value) if math.isfinite(value) else math.nan
            q_ends, dq_ends, _ = delivered.sample(np.array([0.0, duration]))
        ends = np.array([0.0, 1.0])
        speeds = np.array([problem.start_path_speed, problem.end_path_speed])
        boundary_error = float(max(np.max(np.abs(q_ends - path.q(ends))),
                                   np.max(np.abs(dq_ends - path.dq_ds(ends) * speeds[:, None]))))
    except Exception as error:  # the library's own code: its failure is this verdict's reason
        return DeliveredVerification(False, f"{label} raised {type(error).__name__}: {error}", math.nan, math.nan,
                                     math.nan, math.nan, math.nan, 0)
    reasons = [non_finite] if non_finite else []
    if not boundary_error <= tolerances.boundary_speed:
        reasons.append(f"boundary error {boundary_error:.3g} > {tolerances.boundary_speed:g}")
    for name, value in worst.items():
        if not value <= tolerances.torque_violation:
            reasons.append(f"{name} violation {value:.3g} > {tolerances.torque_violation:g}")
    reason = f"{label}: {'; '.join(reasons)}" if reasons else ""
    return DeliveredVerification(not reasons, reason, duration, worst["torque"], worst["velocity"],
                                 worst["acceleration"], boundary_error, count)
