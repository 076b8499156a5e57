"""The joint-velocity cap ṡ <= c(s) and the slides along it.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from toppbench.methods.phase_plane.integrator import KnotCurve
from toppbench.methods.phase_plane.rows import RowCoefficients, active_interval
from toppbench.methods.solution import PhaseProfile
from toppbench.robots.problem import PathProblem


class SlideEnd(str, enum.Enum):
    """How a slide along the velocity cap ends (:func:`ride_cap`); the values sort as the tie
    between two ends at one sample is broken."""

    BRAKE = "brake"
    """The cap falls faster than the arm can brake, the torque MVC drops below it, or a stop of
    the path is next: the profile must brake before."""
    LEAVE = "leave"
    """The cap rises faster than the arm can accelerate: the profile leaves it below."""
    MEET = "meet"
    """The final braking branch is reached."""


@dataclass(frozen=True)
class CurvePiece:
    """A stretch of profile given by samples rather than by an integrated branch (e.g. a slide
    along a joint-velocity cap). ``s`` increasing, shape (K,); ``path_velocity`` shape (K,)."""

    s: np.ndarray
    path_velocity: np.ndarray
    label: str

    @property
    def duration(self) -> float:
        return PhaseProfile(self.s, self.path_velocity).time_law().duration



SLIDE_STEP = 5e-5


def velocity_cap(problem: PathProblem, s: np.ndarray) -> np.ndarray:
    """min_j vmax_j / |dq_j/ds|: the path speed at which some joint reaches its velocity limit."""
    tangent = np.abs(problem.path.dq_ds(np.atleast_1d(s)))
    with np.errstate(divide="ignore"):
        return np.min(np.where(tangent > 0.0, problem.robot.velocity_limit / tangent, np.inf), axis=1)


def cap_accelerations(problem: PathProblem, s: np.ndarray, rows=None):
    """On the velocity cap c(s): (c, the s̈ = c c' that riding it needs, and the lower and upper
    s̈ bounds of the torque and acceleration rows at ṡ = c), each of shape (N,). ``rows(s)`` gives
    the row coefficients (default: exact)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    caps, slopes = joint_caps(problem, s)
    joint = np.argmin(caps, axis=1)
    index = np.arange(s.size)
    # c' of the joint that sets the cap, exact (a finite difference across a kink of the cap, or
    # one-sided at the ends of a sample grid, would misplace the points where riding it changes).
    cap, slope = caps[index, joint], slopes[index, joint]
    count = problem.dof + (problem.dof if problem.robot.acceleration_limit is not None else 0)
    d = rows(s) if rows is not None else RowCoefficients.of(problem.path_constraints(s))
    torque_and_acceleration = RowCoefficients(d.s, *(getattr(d, name)[:, :count] for name in
                                                     ("acceleration", "speed_squared", "speed", "constant", "moving")))
    lower, upper, _, _ = active_interval(torque_and_acceleration, problem.constraint_limit[:count],
                                         np.where(np.isfinite(cap), cap, 0.0))
    with np.errstate(invalid="ignore"):
        required = np.where(np.isfinite(cap), cap * slope, np.nan)
    return cap, required, lower, upper


SLIDE_RATIO = 1.02
"""Largest ratio of the distances to a stop of neighbouring slide knots: the cap grows like 1/d
at a distance d from a stop, and a cubic Hermite of c² over knots d and 1.02 d is within 5e-8
relative of it (at ratio 2, as the uniform knots have 5e-5 from the stop, it dips below zero
and a braking arc "meets" it there)."""


def slide_knots(s_start: float, end: float, s_stop: float | None) -> np.ndarray:
    """The knots of a slide on [s_start, end] (increasing): SLIDE_STEP apart, and where a stop
    of the path lies at ``s_stop`` beyond ``end``, at distances from it growing by SLIDE_RATIO."""
    knots = np.append(np.arange(s_start, end, SLIDE_STEP), end)
    if s_stop is not None and s_stop > end:
        nearest = s_stop - end
        count = int(math.ceil(math.log(max(SLIDE_STEP / (SLIDE_RATIO - 1.0), nearest) / nearest)
                              / math.log(SLIDE_RATIO)))
        near = s_stop - nearest * SLIDE_RATIO ** np.arange(count + 1)
        knots = np.concatenate((knots, near[near > s_start]))
    return np.unique(knots)


def ride_cap(problem: PathProblem, final, s_start: float, rows=None, s_limit: float | None = None,
           s_stop: float | None = None):
    """Follow the joint-velocity cap ṡ = c(s) from s_start while the other limits allow it.

    Riding the cap needs s̈ = c c'(s); it is admissible while that lies in the s̈ interval of the
    torque and acceleration rows at ṡ = c. Returns (piece, kind, s_exit) with kind 'meet' (the
    final braking branch is reached), 'leave' (the cap rises faster than the arm can accelerate)
    or 'brake' (it falls faster than the arm can brake, or the torque MVC drops below it, or the
    slide reaches ``s_limit``: just short of a stop of the path at ``s_stop``, where the cap is
    infinite and the MVC finite at one point only, so no sample sees it), or None when the curve
    that stopped at s_start is not on a rideable velocity cap.
    """
    end = 1.0 if s_limit is None else float(s_limit)
    knots = slide_knots(s_start, end, s_stop)
    s = with_cap_kinks(problem, knots)
    cap, required, lower, upper = cap_accelerations(problem, s, rows)
    if not np.all(np.isfinite(cap[:2])):
        return None
    slack = 1e-9 * np.maximum(np.abs(upper) + np.abs(lower), 1.0)
    low_s, high_s = final.s_range
    final_speed = np.array([final.speed_at(x) if low_s <= x <= high_s else np.inf for x in s])
    meet = final_speed <= cap * (1.0 + 1e-9)
    rise = required > upper + slack
    fall = (required < lower - slack) | (lower > upper + slack)
    if rise[0] or fall[0]:
        return None
    events = [(int(np.argmax(flag)), kind) for flag, kind in ((meet, SlideEnd.MEET), (rise, SlideEnd.LEAVE),
                                                               (fall, SlideEnd.BRAKE))
              if flag.any()]
    if not events and s_limit is not None and knots.size >= 2:
        return CurvePiece(knots, velocity_cap(problem, knots), "velocity cap"), SlideEnd.BRAKE, end
    if not events:
        return None
    k, kind = min(events)
    if kind is SlideEnd.MEET and k > 0:
        gap = lambda x: final.speed_at(x) - float(velocity_cap(problem, np.array([x]))[0])  # noqa: E731
        a_s, b_s = s[k - 1], s[k]
        try:
            s_exit = brentq(gap, max(a_s, low_s), b_s, xtol=1e-14) if gap(max(a_s, low_s)) > 0 else max(a_s, low_s)
        except ValueError:
            s_exit = b_s
    elif kind is SlideEnd.MEET:
        s_exit = s[0]
    else:
        # Locate the exit between samples: where c c' crosses the bound that ends the slide. Where
        # the torque MVC drops below the cap (the s̈ interval at ṡ = c closes at the next sample,
        # c c' not under it there) c c' leaves the interval through either bound, up to where it
        # closes: the first of the two (taking the last sample before would end the slide early).
        closes = (kind is SlideEnd.BRAKE and bool(lower[k] > upper[k] + slack[k])
                  and not bool(required[k] < lower[k] - slack[k]))

        def margin(x: float) -> float:
            _, need, low_x, up_x = cap_accelerations(problem, np.array([x]), rows)
            if kind is SlideEnd.LEAVE:
                return float(up_x[0] - need[0])
            if closes:
                return float(min(need[0] - low_x[0], up_x[0] - need[0]))
            return float(need[0] - low_x[0])
        a_s, b_s = s[max(k - 1, 0)], s[k]
        try:
            s_exit = brentq(margin, a_s, b_s, xtol=1e-13) if margin(a_s) > 0.0 > margin(b_s) else a_s
        except ValueError:
            s_exit = a_s
    grid = np.append(knots[knots < s_exit], s_exit)
    if grid.size < 2:
        return None
    piece = CurvePiece(grid, velocity_cap(problem, grid), "velocity cap")
    return piece, kind, float(s_exit)



def joint_caps(problem: PathProblem, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """vmax_j / |q'_j| and its s-derivative for every joint, shape (N, n) each."""
    tangent, curvature = problem.path.dq_ds(s), problem.path.d2q_ds2(s)
    limit = problem.robot.velocity_limit
    if limit is None:
        raise ValueError("joint caps need the robot's velocity_limit")
    with np.errstate(divide="ignore", invalid="ignore"):
        caps = np.where(tangent != 0.0, limit / np.abs(tangent), np.inf)
        slopes = np.where(tangent != 0.0, -limit * np.sign(tangent) * curvature / tangent**2, 0.0)
    return caps, slopes


def cap_kinks(problem: PathProblem, s: np.ndarray) -> dict[int, float]:
    """The cap's kinks between the samples s (N,) increasing: {k: s of the kink in (s_k, s_k+1)}
    where the joint that sets the cap changes (one per interval)."""
    caps, _ = joint_caps(problem, s)
    joint = np.argmin(caps, axis=1)
    out = {}
    for k in (int(k) for k in np.flatnonzero(joint[1:] != joint[:-1])):
        j, nxt = joint[k], joint[k + 1]

        def gap(x: float, j: int = j, nxt: int = nxt) -> float:
            row = joint_caps(problem, np.array([x]))[0][0]
            return float(row[j] - row[nxt])
        try:
            out[k] = brentq(gap, s[k], s[k + 1], xtol=1e-15)
        except ValueError:
            out[k] = 0.5 * (s[k] + s[k + 1])
    return out


def with_cap_kinks(problem: PathProblem, s: np.ndarray) -> np.ndarray:
    """Samples s (N,) with a point just before and just after each kink of the cap added: the
    margin of a slide jumps at a kink, and the stretch after it where the cap falls faster than
    the arm can brake, or the one before it where the cap rises faster than the arm can
    accelerate, may be narrower than the sample spacing (at the kink itself either joint sets
    the cap, and neither one-sided c' is seen)."""
    kinks = np.array(list(cap_kinks(problem, s).values()))
    return np.unique(np.concatenate((s, np.minimum(kinks + KINK_OFFSET, s[-1]),
                                     np.maximum(kinks - KINK_OFFSET, s[0]))))


KINK_OFFSET = 1e-12


def cap_curve(problem: PathProblem, piece: CurvePiece) -> KnotCurve:
    """A cap slide as a knot curve: b = c², b' = 2 c c' of the joint that sets the cap, with an
    exact knot (and one-sided slopes) where that joint changes, the cap's kinks."""
    s = np.asarray(piece.s, dtype=float)
    caps, slopes = joint_caps(problem, s)
    joint = np.argmin(caps, axis=1)
    knot_list, start, end = [s[0]], [], []
    index = np.arange(s.size)
    cap, slope = caps[index, joint], slopes[index, joint]
    kinks = cap_kinks(problem, s)
    for k in range(s.size - 1):
        j, nxt = joint[k], joint[k + 1]
        if j != nxt:
            kink = kinks[k]
            if s[k] < kink < s[k + 1]:
                kink_caps, kink_slopes = joint_caps(problem, np.array([kink]))
                value = min(kink_caps[0, j], kink_caps[0, nxt])
                start.append(2.0 * cap[k] * slope[k])
                end.append(2.0 * value * kink_slopes[0, j])
                knot_list.append(kink)
                start.append(2.0 * value * kink_slopes[0, nxt])
                end.append(2.0 * cap[k + 1] * slope[k + 1])
                knot_list.append(s[k + 1])
                continue
            # The kink on a knot (a slide ends at the kink where braking takes over): the joint at
            # that knot is either one, and the interval takes both end slopes from the joint that
            # sets the cap inside it (the other's slope bent the Hermite 7.5e-5 above the cap).
            owner = j if kink >= s[k + 1] else nxt if kink <= s[k] else None
            if owner is not None:
                start.append(2.0 * caps[k, owner] * slopes[k, owner])
                end.append(2.0 * caps[k + 1, owner] * slopes[k + 1, owner])
                knot_list.append(s[k + 1])
                continue
        start.append(2.0 * cap[k] * slope[k])
        end.append(2.0 * cap[k + 1] * slope[k + 1])
        knot_list.append(s[k + 1])
    knots = np.array(knot_list)
    return KnotCurve(knots, velocity_cap(problem, knots) ** 2, np.array(start), np.array(end))

