"""Profile assembly from integrated branches, the determining rows along it, and the self-check."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toppbench.methods.integration import BACKWARD, FORWARD, JUNCTION_GAP, Branch, KnotCurve, Segment
from toppbench.methods.phase_plane import PathTable, RowCoefficients
from toppbench.methods.solution import ACCEPTED_VIOLATION, PhaseProfile, SmoothPhaseProfile
from toppbench.robots.problem import PathProblem


def _cut_steps(edges: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Times that cut step i of ``edges`` into ``counts[i]`` equal pieces, and each time's step."""
    step = np.repeat(np.arange(edges.size - 1), counts)
    first = np.concatenate(([0], np.cumsum(counts)[:-1]))
    fraction = (np.arange(step.size) - np.repeat(first, counts)) / np.repeat(counts, counts)
    times = edges[step] + (edges[step + 1] - edges[step]) * fraction
    return np.concatenate((times, edges[-1:])), np.concatenate((step, [edges.size - 2]))


@dataclass(frozen=True)
class _Samples:
    """Samples of one segment in branch order: distance, ṡ, the step of each, and s."""

    distance: np.ndarray
    path_velocity: np.ndarray
    step: np.ndarray
    s: np.ndarray


def _samples(branch: Branch, segment: Segment, times: np.ndarray, step: np.ndarray) -> _Samples:
    """Segment samples at ``times`` as consistent (s, ṡ) pairs.

    s is rounded to a double; ṡ is moved to that rounded s along the curve
    (ṡ² changes by d(ṡ²)/d(distance) × the rounding), so that neighbouring pairs stay
    consistent even where the knots are closer than the spacing of doubles near s = 1.
    Samples whose rounded s repeats the previous one are dropped.
    """
    distance, sd = np.asarray(segment.solution(times))
    s = branch.to_s(distance)
    keep = np.concatenate(([True], np.diff(s) * branch.direction > 0.0))
    distance, sd, step, s = distance[keep], sd[keep], step[keep], s[keep]
    if s.size > 1:
        rounding = branch.direction * (s - branch.origin) - distance
        slope = np.gradient(sd**2, distance)
        sd = np.sqrt(np.maximum(sd**2 + slope * rounding, 0.0))
    return _Samples(distance, sd, step, s)


def _interval_error(problem: PathProblem, samples: _Samples, step_weight: np.ndarray) -> np.ndarray:
    """Estimated relative torque error of each constant-s̈ interval between samples.

    Between two samples the time law replaces s̈(s) by its mean, which moves joint k's torque
    by up to ``|m_k| |Δs̈| / 2``; relative to the limit that is ``w |Δs̈| / 2`` with
    ``w = max_k |m_k| / τmax_k`` (taken per integration step).
    """
    # The same pairs the time law will use: rounded s, corrected ṡ.
    accel = np.diff(samples.path_velocity**2) / (2.0 * np.diff(samples.s))
    jump = np.abs(np.diff(accel))
    if not jump.size:
        return np.zeros(accel.size)
    change = np.concatenate(([jump[0]], np.maximum(jump[:-1], jump[1:]), [jump[-1]]))
    return step_weight[samples.step[:-1]] * change / 2.0


def _branch_samples(
    problem: PathProblem, branch: Branch, t_from: float, t_to: float, tolerance: float, max_knots: int
) -> tuple[list[np.ndarray], list[np.ndarray], float]:
    """Dense (s, ṡ) samples of each segment of ``branch`` between branch times t_from and t_to.

    Knots are placed so that the constant-s̈ time law moves no joint torque by more than
    ``tolerance`` of its limit (see :func:`_interval_error`); the error of an interval falls
    like its length, so a step whose error is E with k pieces gets ``k E / tolerance`` pieces.
    When that needs more than ``max_knots`` samples the tolerance is relaxed evenly.
    Returns per-segment s and ṡ arrays (in branch order) and the largest remaining error estimate.
    """
    probe = 8
    plans = []
    for segment in branch.segments:
        if segment.t_start >= t_to:
            break
        if segment.t_end <= t_from:
            continue
        edges = segment.steps(t_from, t_to)
        edge_s = np.clip(branch.to_s(np.asarray(segment.solution(edges))[0]), 0.0, 1.0)
        edge_weight = np.max(np.abs(RowCoefficients.of(problem.path_constraints(edge_s)).acceleration)
                             / problem.constraint_limit, axis=1)
        step_weight = np.maximum(edge_weight[:-1], edge_weight[1:])
        counts = np.full(edges.size - 1, probe)
        samples = _samples(branch, segment, *_cut_steps(edges, counts))
        error = _interval_error(problem, samples, step_weight) if samples.s.size > 1 else np.zeros(0)
        per_step = np.zeros(counts.size)
        np.maximum.at(per_step, samples.step[:-1], error)
        plans.append((segment, edges, step_weight, per_step * probe))
    needed = sum(float(np.sum(np.maximum(e / tolerance, 2.0))) for *_, e in plans)
    effective = tolerance * max(1.0, needed / max_knots)
    s_parts, sd_parts, worst = [], [], 0.0
    for segment, edges, step_weight, error_per_piece in plans:
        counts = np.maximum(np.ceil(error_per_piece / effective), 2).astype(int)
        samples = _samples(branch, segment, *_cut_steps(edges, counts))
        if samples.s.size > 1:
            worst = max(worst, float(np.max(_interval_error(problem, samples, step_weight), initial=0.0)))
        s_parts.append(samples.s)
        sd_parts.append(samples.path_velocity)
    return s_parts, sd_parts, worst


def _join_parts(s_parts: list[np.ndarray], sd_parts: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Parts listed in path order (each increasing in s) as one increasing profile: the samples
    of a part that fall within JUNCTION_GAP of (or before) the end of the parts before it are dropped."""
    s_out, sd_out, last = [], [], -np.inf
    for s, sd in zip(s_parts, sd_parts):
        keep = s > last + (JUNCTION_GAP if np.isfinite(last) else 0.0)
        if np.any(keep):
            s_out.append(s[keep])
            sd_out.append(sd[keep])
            last = float(s[keep][-1])
    return np.concatenate(s_out), np.concatenate(sd_out)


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


def assemble_profile(
    problem: PathProblem, pieces: list, tolerance: float, max_knots: int
) -> tuple[PhaseProfile, float]:
    """One increasing profile from pieces listed in path order.

    A piece is (branch, t_from, t_to), the stretch of branch time it contributes (forward pieces
    run with s, backward pieces against it and are reversed), or a :class:`CurvePiece`. Returns
    the profile and the largest remaining estimate of the constant-s̈ error (see
    :func:`_branch_samples`).
    """
    s_parts, sd_parts, worst = [], [], 0.0
    budget = max(max_knots // max(len(pieces), 1), 16)
    for piece in pieces:
        if isinstance(piece, CurvePiece):
            s_parts.append(piece.s)
            sd_parts.append(piece.path_velocity)
            continue
        branch, t_from, t_to = piece
        s_list, sd_list, error = _branch_samples(problem, branch, t_from, t_to, tolerance, budget)
        worst = max(worst, error)
        if branch.direction == BACKWARD:
            s_list, sd_list = [part[::-1] for part in s_list[::-1]], [part[::-1] for part in sd_list[::-1]]
        s_parts += s_list
        sd_parts += sd_list
    s, sd = _join_parts(s_parts, sd_parts)
    sd = np.maximum(sd, 0.0)
    s[0], s[-1] = max(s[0], 0.0), min(s[-1], 1.0)
    return PhaseProfile(s, sd), worst


def joint_intervals(problem: PathProblem, branch: Branch, t_from: float, t_to: float) -> list[dict]:
    """The determining joint along the used part [t_from, t_to] of a branch, as s intervals."""
    names = problem.constraint_names
    rows = []
    for segment in branch.segments:
        if segment.t_start >= t_to:
            break
        if segment.t_end <= t_from:
            continue
        ends = np.asarray(segment.solution([max(segment.t_start, t_from), min(segment.t_end, t_to)]))[0]
        s_a, s_b = (float(v) for v in branch.to_s(ends))
        rows.append(
            {
                "s_from": min(s_a, s_b),
                "s_to": max(s_a, s_b),
                "joint": names[segment.joint],
                "joint_index": segment.joint,
                "sign": segment.sign,
                "branch": "forward" if branch.direction == FORWARD else "backward",
            }
        )
    return rows


SELF_CHECK_SAMPLES = 4000
SELF_CHECK_TOLERANCE = ACCEPTED_VIOLATION
"""A profile whose own check finds a larger relative excess is not called ``ok``: the verifier's
default, so that the method's word and the verifier's agree (a real answer is far inside it, an
assembly error far outside)."""


def self_check(problem: PathProblem, profile) -> tuple[float, float, str]:
    """The largest relative excess of any constraint row over its bound on the profile's own
    time law, at both ends of SELF_CHECK_SAMPLES intervals spread over the profile, with the
    method's path coefficients (not the verifier's inverse dynamics): (excess, s, row name)."""
    law = profile.time_law()
    count = law.path_acceleration.size
    index = np.unique(np.linspace(0, count - 1, min(SELF_CHECK_SAMPLES, count)).astype(int))
    limit = problem.constraint_limit
    worst, where, name = 0.0, 0.0, ""
    for end in (0, 1):
        s = law.s[index + end]
        rows = problem.path_constraints(s)
        sd = law.path_velocity[index + end]
        sdd = law.path_acceleration[index]
        torque = rows.torque(sdd, sd)
        excess = np.max(np.abs(torque) / limit - 1.0, axis=1)
        k = int(np.argmax(excess))
        if excess[k] > worst:
            worst, where = float(excess[k]), float(s[k])
            name = problem.constraint_names[int(np.argmax(np.abs(torque[k]) / limit))]
    return worst, where, name


def smooth_self_check(problem: PathProblem, profile: SmoothPhaseProfile, table: PathTable,
                      at_midpoints: bool = False) -> tuple[float, float, str]:
    """The largest relative excess of any constraint row over its bound on a
    :class:`SmoothPhaseProfile`, at every knot with both one-sided s̈ (the end of the interval
    before it and the start of the one after), or with ``at_midpoints`` at the middle of every
    interval (b and s̈ of the cubic Hermite there; intervals shorter than
    :data:`toppbench.methods.kernels.MIDPOINT_MIN_LENGTH` are left to their knots), with the
    engine's ``table`` of row coefficients (compiled). Returns (excess, s, row name); the excess
    is clipped at 0 from below."""
    from toppbench.methods.kernels import knot_excess, read_only

    # Read-only views, whether the profile's arrays are or not: the one version warm-up compiles.
    knots = (read_only(v) for v in (profile.s, profile.path_velocity, profile.path_acceleration_start,
                                    profile.path_acceleration_end))
    excess, where, row = knot_excess(table.breakpoints, table.mid, table.half, table.coefficients,
                                     table.moving_coefficient, table.rows, table.dof,
                                     np.ascontiguousarray(problem.constraint_limit, dtype=float), *knots, at_midpoints)
    return max(float(excess), 0.0), float(where), problem.constraint_names[int(row)]


MAX_PROFILE_KNOTS = 20_000
"""A smooth profile with more knots than this is thinned (:func:`thin_curve`)."""

THINNING_TOLERANCE = 1e-10
"""How far a thinned curve may move b = ṡ² and s̈ at a dropped knot (and at the middles of the
two intervals it joined), relative to max(b, |s̈|) there."""


def _hermite(s0, s1, b0, b1, m0, m1, s):
    """b and db/ds of the cubic Hermite on [s0, s1] at s (all arrays of one shape)."""
    h = s1 - s0
    x = (s - s0) / h
    b = ((1 + 2 * x) * (1 - x) ** 2 * b0 + x * (1 - x) ** 2 * h * m0 + x * x * (3 - 2 * x) * b1
         + x * x * (x - 1) * h * m1)
    slope = ((6 * x * x - 6 * x) * b0 / h + (3 * x * x - 4 * x + 1) * m0 + (6 * x - 6 * x * x) * b1 / h
             + (3 * x * x - 2 * x) * m1)
    return b, slope


def thin_curve(curve: KnotCurve, tolerance: float = THINNING_TOLERANCE, max_knots: int = MAX_PROFILE_KNOTS,
               rounds: int = 8) -> KnotCurve:
    """``curve`` with fewer knots while it has more than ``max_knots``.

    A knot k is dropped, joining intervals k−1 and k into one, only where s̈ is continuous there
    (the two one-sided slopes are equal: never at a switch, an event or a cap kink) and the one
    cubic Hermite reproduces b and db/ds at s_k (the integrator's exact values) and the two old
    Hermites at their middles to ``tolerance`` relative to max(b, |s̈|). Each round tries every
    other knot (so joined intervals never overlap); at most ``rounds`` rounds.
    """
    for _ in range(rounds):
        if curve.s.size <= max_knots:
            break
        s, b, m0, m1 = curve.s, curve.b, curve.slope_start, curve.slope_end
        k = np.arange(1, s.size - 1, 2)
        ok = m1[k - 1] == m0[k]
        left, right = s[k - 1], s[k + 1]
        checks = [(s[k], b[k], m0[k])]
        for lo in (k - 1, k):
            middle = 0.5 * (s[lo] + s[lo + 1])
            checks.append((middle, *_hermite(s[lo], s[lo + 1], b[lo], b[lo + 1], m0[lo], m1[lo], middle)))
        for at, b_old, slope_old in checks:
            b_new, slope_new = _hermite(left, right, b[k - 1], b[k + 1], m0[k - 1], m1[k], at)
            scale = np.maximum(np.abs(b_old), 0.5 * np.abs(slope_old))
            ok &= ((np.abs(b_new - b_old) <= tolerance * scale)
                   & (0.5 * np.abs(slope_new - slope_old) <= tolerance * scale))
        if not np.any(ok):
            break
        drop = k[ok]
        keep = np.ones(s.size, dtype=bool)
        keep[drop] = False
        # Interval k−1 now runs to s_k+1: it keeps its start slope and takes interval k's end slope.
        end = m1.copy()
        end[drop - 1] = m1[drop]
        intervals = np.ones(s.size - 1, dtype=bool)
        intervals[drop] = False
        curve = KnotCurve(s[keep], b[keep], m0[intervals], end[intervals])
    return curve
