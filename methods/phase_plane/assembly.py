"""Profile assembly on the compiled engine: the profile built so far, its thinning and self-check.
"""

from __future__ import annotations

import bisect
import enum
import math
from dataclasses import dataclass

import numpy as np

from toppbench.methods.phase_plane.integrator import BranchEvent, CompiledBranch, KnotCurve
from toppbench.methods.phase_plane.table import PathTable
from toppbench.methods.phase_plane.velocity_cap import velocity_cap
from toppbench.methods.solution import ACCEPTED_VIOLATION, SmoothPhaseProfile, Solution, Status
from toppbench.robots.problem import PathProblem

SELF_CHECK_SAMPLES = 4000
SELF_CHECK_TOLERANCE = ACCEPTED_VIOLATION
"""A profile whose own check finds a larger relative excess is not called ``ok``: the verifier's
default, so that the method's word and the verifier's agree (a real answer is far inside it, an
assembly error far outside)."""

def smooth_self_check(problem: PathProblem, profile: SmoothPhaseProfile, table: PathTable,
                      at_midpoints: bool = False) -> tuple[float, float, str]:
    """The largest relative excess of any constraint row over its bound on a
    :class:`SmoothPhaseProfile`, at every knot with both one-sided s̈ (the end of the interval
    before it and the start of the one after), or with ``at_midpoints`` at the middle of every
    interval (b and s̈ of the cubic Hermite there; intervals shorter than
    :data:`toppbench.methods.phase_plane.kernels.excess.MIDPOINT_MIN_LENGTH` are left to their knots), with the
    engine's ``table`` of row coefficients (compiled). Returns (excess, s, row name); the excess
    is clipped at 0 from below."""
    from toppbench.methods.phase_plane.kernels.excess import knot_excess
    from toppbench.methods.phase_plane.kernels.settings import read_only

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


THINNING_MIN_DROPPED = 0.01
"""The fraction of its knots a round of :func:`thin_curve` must drop for another round to follow."""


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
    other knot (so joined intervals never overlap); at most ``rounds`` rounds, and none after one
    that drops fewer than :data:`THINNING_MIN_DROPPED` of the knots (where the profile's own
    accuracy holds nearly every knot, as on a long path's branches, more rounds drop a few knots
    at the cost of a full pass each).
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
        last_round = drop.size < THINNING_MIN_DROPPED * s.size
        keep = np.ones(s.size, dtype=bool)
        keep[drop] = False
        # Interval k−1 now runs to s_k+1: it keeps its start slope and takes interval k's end slope.
        end = m1.copy()
        end[drop - 1] = m1[drop]
        intervals = np.ones(s.size - 1, dtype=bool)
        intervals[drop] = False
        curve = KnotCurve(s[keep], b[keep], m0[intervals], end[intervals])
        if last_round:
            break
    return curve


class PieceKind(str, enum.Enum):
    """What a profile piece without a branch is."""

    SLIDE = "slide"
    """A slide along the velocity cap."""
    BRIDGE = "bridge"
    """A singular point's bridge between its two arcs' starts (not integrated)."""


@dataclass
class ProfilePiece:
    """A stretch of the profile: a knot curve in increasing s, from a branch (or a cap slide)."""

    curve: KnotCurve
    branch: CompiledBranch | None
    label: str = ""
    kind: PieceKind = PieceKind.SLIDE  # of a piece without a branch

    def cut(self, s_from: float, s_to: float) -> ProfilePiece:
        return ProfilePiece(self.curve.cut(s_from, s_to), self.branch, self.label, self.kind)

    @property
    def duration(self) -> float:
        low, high = self.curve.s_range
        if self.branch is None:
            return self.curve.profile().time_law().duration
        return abs(self.branch.time_at(high) - self.branch.time_at(low))


def same_mvc_point(first, second, step: float, tolerance: float = 1e-7) -> bool:
    """Whether two branches that stopped on the MVC (their :class:`BranchStop` s) stopped at one
    point, reached from its two sides: ṡ agrees to ``tolerance`` relative (the profile's) and s
    to ``step``, the singular step (the scale below which the method takes a point of the phase
    plane as one). The profile's self-check judges the junction."""
    return bool(abs(first.s - second.s) <= step and abs(first.path_velocity - second.path_velocity)
                <= tolerance * max(first.path_velocity, second.path_velocity, 1e-12))


def continues_profile(profile: KnotProfile, end: BranchEvent, tolerance: float = 1e-6) -> bool:
    """Whether a braking arc's meet ``end`` is on the profile: ṡ agrees there to ``tolerance``
    relative."""
    on_profile = profile.speed(end.s)
    return bool(np.isfinite(on_profile)
                and abs(on_profile - end.path_velocity) <= tolerance * max(on_profile, 1e-12))


def on_curve(curve: KnotCurve, stop, tolerance: float = 1e-9) -> bool:
    """Whether the point where a branch stopped, ``stop`` (its s and path_velocity), lies on
    ``curve``: ṡ agrees there to ``tolerance`` relative."""
    low, high = curve.s_range
    if not low <= stop.s <= high:
        return False
    speed = curve.speed_at(stop.s)
    return bool(np.isfinite(speed) and abs(speed - stop.path_velocity) <= tolerance * max(speed, 1e-12))


class KnotProfile:
    """The profile built so far on the compiled engine: pieces covering [0, s_end] in path order.

    :meth:`curve` is the join of the pieces (:meth:`KnotCurve.join`, bitwise) kept in one buffer
    that grows as pieces come and is truncated where a cut changes them, so that a solve with
    many braking arcs copies each knot once, not once per arc. The curve it returns is a view of
    that buffer: valid until the next :meth:`cut` (a solve uses it as the next arcs' meet curve
    and copies it into its answer).
    """

    INITIAL_CAPACITY = 4096

    def __init__(self) -> None:
        self.pieces: list[ProfilePiece] = []
        # Rows s, b, slope_start, slope_end of the joined curve: knots [0, _count) of the first
        # two rows and intervals [0, _count - 1) of the last two. _ends[i]: knots after piece i.
        self._buffer = np.empty((4, self.INITIAL_CAPACITY))
        self._count = 0
        self._ends: list[int] = []
        self._highs: list[float] = []  # each piece's last s, for :meth:`speed` and :meth:`cut`
        self._increasing = True  # whether those ends never decrease (the pieces before s found by bisection)

    @property
    def s_end(self) -> float:
        return self._highs[-1] if self._highs else 0.0

    def add(self, piece: ProfilePiece) -> None:
        if piece.curve.s.size >= 2:
            high = float(piece.curve.s[-1])
            self._increasing = self._increasing and (not self._highs or high >= self._highs[-1])
            self.pieces.append(piece)
            self._highs.append(high)

    def _ending_before(self, s: float) -> int:
        """How many pieces from the first end before s (none of them holds s)."""
        return bisect.bisect_left(self._highs, s) if self._increasing else 0

    def _append(self, parts: tuple[list[np.ndarray], ...]) -> None:
        """Write the parts of one piece (s, b, slope_start, slope_end lists) after the knots so far."""
        added = sum(part.size for part in parts[0])
        needed = self._count + added
        if needed > self._buffer.shape[1]:
            grown = np.empty((4, max(needed, 2 * self._buffer.shape[1])))
            grown[:, : self._count] = self._buffer[:, : self._count]
            self._buffer = grown
        for row, offset in ((0, self._count), (1, self._count), (2, self._count - 1), (3, self._count - 1)):
            at = max(offset, 0)
            for part in parts[row]:
                self._buffer[row, at: at + part.size] = part
                at += part.size
        self._count = needed

    def curve(self) -> KnotCurve:
        """The pieces as one curve, :meth:`KnotCurve.join` of them (bitwise), valid until the next cut."""
        buffer = self._buffer
        for piece in self.pieces[len(self._ends):]:
            curve = piece.curve
            if self._count == 0:
                parts: tuple[list[np.ndarray], ...] | None = ([curve.s], [curve.b], [curve.slope_start],
                                                              [curve.slope_end])
            else:
                parts = curve.parts_after(float(buffer[0, self._count - 1]), float(buffer[1, self._count - 1]))
            if parts is not None:
                self._append(parts)
                buffer = self._buffer
            self._ends.append(self._count)
        n = self._count
        return KnotCurve(buffer[0, :n], buffer[1, :n], buffer[2, : max(n - 1, 0)], buffer[3, : max(n - 1, 0)])

    def speed(self, s: float) -> float:
        """ṡ at s on the first piece (in path order) that holds s; NaN past the profile."""
        for piece in self.pieces[self._ending_before(s):]:
            low, high = piece.curve.s_range
            if low <= s <= high:
                return piece.curve.speed_at(s)
        return math.nan

    def cut(self, s: float) -> None:
        """Keep the profile on [0, s] only."""
        before = self._ending_before(s)  # the pieces ending before s are kept as they are
        kept, highs = self.pieces[:before], self._highs[:before]
        for piece in self.pieces[before:]:
            low, high = piece.curve.s_range
            if high <= s:
                kept.append(piece)
            elif low < s:
                kept.append(piece.cut(low, s))
            else:
                continue
            highs.append(float(kept[-1].curve.s[-1]))
        unchanged = next((i for i in range(before, len(kept)) if kept[i] is not self.pieces[i]), len(kept))
        del self._ends[unchanged:]
        self._count = self._ends[-1] if self._ends else 0
        self.pieces, self._highs = kept, highs
        # A prefix of increasing ends is increasing: only the pieces after it are compared.
        start = before if self._increasing else 0
        self._increasing = all(highs[i] <= highs[i + 1] for i in range(max(start - 1, 0), len(highs) - 1))


def finish(problem: PathProblem, table: PathTable, profile: KnotProfile, points_used: list[dict]) -> Solution:
    """The answer from the profile built: thinned, checked under the velocity cap and at every
    knot and interval middle, with the determining rows and the integrated duration."""
    # At most MAX_PROFILE_KNOTS knots where the error allows it (cap slides are sampled densely).
    curve = thin_curve(profile.curve())
    smooth = curve.profile()
    if problem.robot.velocity_limit is not None:
        # Cheap self-check before claiming success: the profile must stay under the cap (to the
        # verifier's tolerance, as every check that decides `ok`).
        over = smooth.path_velocity > velocity_cap(problem, smooth.s) * (1.0 + SELF_CHECK_TOLERANCE)
        if np.any(over):
            s_over = float(smooth.s[int(np.argmax(over))])
            return Solution(Status.FAILED, f"the assembled profile exceeds the joint-velocity cap "
                            f"at s={s_over:.6g} "
                            "(a velocity-cap configuration this method does not handle yet)", smooth,
                            details={"switching_points": points_used})
    excess, s_bad, row = smooth_self_check(problem, smooth, table)
    # Between the knots too: the cubic Hermite may leave the limits where the knots do not.
    between, s_between, row_between = smooth_self_check(problem, smooth, table, at_midpoints=True)
    if max(excess, between) > SELF_CHECK_TOLERANCE:
        worst, s_bad, row = max((excess, s_bad, row), (between, s_between, row_between))
        return Solution(Status.FAILED, f"the assembled profile exceeds the limit of {row} by {worst:.3g} at "
                        f"s={s_bad:.6g} (a switching configuration this method does not handle yet)", smooth,
                        details={"switching_points": points_used, "self_check_excess": excess,
                                 "self_check_midpoint_excess": between})
    names = problem.constraint_names
    determining = []
    for piece in profile.pieces:
        low, high = piece.curve.s_range
        if piece.branch is None:
            determining.append({"s_from": low, "s_to": high, "joint": piece.label, "joint_index": -1, "sign": 0.0,
                                "branch": piece.kind.value})
        else:
            determining += piece.branch.determining(names, low, high)
    details = {
        "switching_points": points_used,
        # The branches and cap slides (the singular points' bridges are not integrated, as on the oracle).
        "integrated_duration": float(sum(piece.duration for piece in profile.pieces
                                         if piece.kind is not PieceKind.BRIDGE)),
        "time_law_duration": smooth.time_law().duration,
        "profile_knots": int(smooth.s.size),
        "self_check_excess": excess,
        "self_check_midpoint_excess": between,
        "determining_joint": determining,
        "switch_count": len(points_used) + 1,
    }
    return Solution(Status.OK, "", smooth, details=details)

