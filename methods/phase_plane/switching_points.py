"""Switching points on the MVC: where braking and accelerating arcs leave it (the search of
``switching-robust``).
"""

from __future__ import annotations

import enum
import functools
import heapq
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from toppbench.methods.phase_plane.integrator import KnotCurve
from toppbench.methods.phase_plane.rows import RowCoefficients
from toppbench.methods.phase_plane.table import PathTable
from toppbench.methods.phase_plane.velocity_cap import cap_accelerations, velocity_cap, with_cap_kinks
from toppbench.robots.problem import PathProblem

START_TOLERANCE = 1e-7  # on the MVC the s̈ interval is a point; accept its round-off closure
SWITCH_STEP = 1e-7  # the half-width of Δ's central differences in the switching-point search
ROOT_XTOL = 1e-15  # the absolute tolerance of a singular point's s* (the zero of an inertia term)
TANGENT_XTOL = 1e-13  # the same of a tangent point's s (the zero of Δ)
START_XTOL, START_RTOL = 1e-18, 1e-15  # the tolerances of b = ṡ² at an arc's start beside a singular point
FINE_INTERVALS, FINE_SAMPLES = 4, 400  # the finer scan of Δ after a forward branch's stop on the MVC


class PointKind(str, enum.Enum):
    """Where a forward branch of ``switching-robust`` starts: a kind of switching point on the
    MVC, the path's start, or where the profile enters or leaves a velocity-cap slide."""

    START = "start"
    TANGENT = "tangent"
    """Δ turns from + to − (a tangent point of the MVC, or a kink at a waypoint)."""
    SINGULAR = "singular"
    """The inertia term of the joint bounding the MVC crosses zero."""
    DISCONTINUITY = "discontinuity"
    """The MVC drops (Coulomb friction changing sign): the point on its lower side."""
    STOP = "stop"
    """The path stops (dq/ds = 0 on every joint)."""
    VELOCITY_CAP = "velocity cap"
    """The velocity cap becomes rideable again."""
    CAP_ENTER = "velocity cap (enter)"
    CAP_LEAVE = "velocity cap (leave)"


@dataclass(frozen=True)
class SwitchingPoint:
    """A point on the MVC from which braking (backward) and accelerating (forward) arcs leave.

    ``backward_start`` and ``forward_start`` are (s, ṡ); they differ only at singular points,
    where the arcs start one small step away on either side, and ``bridge`` (at a
    singular point) is the profile between them: knots at the two starts and at the point.
    """

    s: float
    path_velocity: float
    kind: PointKind
    backward_start: tuple[float, float]
    forward_start: tuple[float, float]
    bridge: KnotCurve | None = field(default=None, compare=False)  # derived from the point (arrays)


class MvcAnalysis:
    """The MVC on a grid and its switching points.

    The rows come from the engine's table (:class:`PathTable`), and the root findings and the
    singular points' starts run in compiled code (:mod:`toppbench.methods.phase_plane.kernels.singular`), in
    the arithmetic of the NumPy/SciPy forms of the tests' oracle (scipy's brentq iterates
    included), which override the row-source methods below (``rows`` to ``_waypoint_kink``): on
    the table's rows the two give the same points bitwise (tests/test_methods/test_singular_kernels.py
    holds them together).
    """

    def __init__(self, problem: PathProblem, grid: int, singular_step: float, table: PathTable) -> None:
        self.problem = problem
        self.limit = problem.constraint_limit
        self.table = table
        self.singular_step = singular_step
        self.s = np.linspace(0.0, 1.0, grid + 1)
        self.mvc = self._mvc(self.s)
        self.hidden_intervals: list[tuple[float, float]] = []  # grid intervals _hidden_singular_points saw

    # ----------------------------------------------------------------- the row source: the table
    def rows(self, s: np.ndarray) -> RowCoefficients:
        """The row coefficients at samples s (N,)."""
        return self.table.row_coefficients(s)

    def _mvc(self, s: np.ndarray) -> np.ndarray:
        """The MVC at samples s (N,) in [0, 1]."""
        return self.table.mvc(s, self.limit)

    def _mvc_acceleration(self, s: np.ndarray, mvc: np.ndarray) -> np.ndarray:
        """s̈ on the MVC at samples s (N,) where the MVC is ``mvc`` (N,)."""
        return self.table.mvc_acceleration(s, self.limit, mvc)

    def at(self, s: float | np.ndarray) -> np.ndarray:
        """The MVC at s (a float or shape (N,)), clipped to [0, 1]; shape (N,)."""
        return self._mvc(np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, 1.0))

    def switch_function(self, s: np.ndarray, step: float = SWITCH_STEP, mvc: np.ndarray | None = None) -> np.ndarray:
        """Δ(s) = s̈_mvc/ṡ_mvc − dṡ_mvc/ds, with the derivative by central differences; ``mvc``
        (shape of s), if given, is the MVC at s already known (the compiled engine reuses it).
        Where that MVC is 0 (no speed up from rest is admissible) Δ is NaN: s̈_mvc/ṡ_mvc is 0/0."""
        s = np.atleast_1d(s)
        if mvc is not None and not np.all(mvc > 0.0):
            delta = np.full(s.size, np.nan)
            moving = mvc > 0.0
            if np.any(moving):
                delta[moving] = self.table.switch_function(s[moving], self.limit, step, mvc[moving])
            return delta
        return self.table.switch_function(s, self.limit, step, mvc)

    @functools.cached_property
    def floor(self) -> np.ndarray:
        """The grid nodes (mask, shape (N,)) where the MVC is 0: no path speed is admissible there
        (where rest alone is inadmissible the MVC is the top of the band above the floor of the
        admissible speeds, see :meth:`speed_floor`); no Δ, no candidate next to them."""
        return ~(self.mvc > 0.0) & np.isfinite(self.mvc)

    def speed_floor(self, s: float) -> float:
        """The floor of the admissible path speeds at s: 0 where rest is admissible, else the least
        ṡ > 0 of the band whose top is the MVC (centripetal terms help against gravity); NaN where
        no speed is admissible. Compiled (:func:`~toppbench.methods.phase_plane.kernels.mvc.band_values`)."""
        from toppbench.methods.phase_plane.kernels.mvc import band_values

        floor, _ = band_values(*self._compiled_table, np.array([min(max(float(s), 0.0), 1.0)]))
        return float(floor[0])

    def on_floor(self, s: float, path_velocity: float) -> bool:
        """Whether a branch's stop (s, ṡ) on a closed s̈ interval is at the floor of the admissible
        speeds (closer to it than to the MVC), not at the MVC."""
        top = float(self.at(s)[0])
        if not path_velocity < top * (1.0 - 1e-3):  # at the MVC (most stops): no floor to look for
            return False
        floor = self.speed_floor(s)
        return floor > 0.0 and path_velocity < 0.5 * (floor + top)

    def singular_joints(self, a: float, b: float) -> list[int]:
        """Every joint whose m_j changes sign in [a, b] and bounds the MVC there (a grid
        interval may hold the singular points of several), in increasing joint index; compiled
        (each s* is kept for the interval's other callers)."""
        from toppbench.methods.phase_plane.kernels import singular as singular_kernels

        a, b = float(a), float(b)
        found = self._grid_singular_joints.get((a, b))
        if found is None:  # not a grid interval with a sign change of some m_j
            codes, roots, kept = singular_kernels.singular_joints_on(
                *self._compiled_table, np.array([a]), np.array([b]), ROOT_XTOL,
                singular_kernels.BRENT_RTOL_DEFAULT, singular_kernels.BRENT_MAXITER_DEFAULT)
            found = self._keep_singular_roots(a, b, int(codes[0]), roots[0].tolist(), kept[0].tolist())
        code, joints = found
        if code != singular_kernels.BRENT_CONVERGED:
            singular_kernels.raise_for(code, f"the zero of an inertia term in [{a}, {b}]")
        return list(joints)

    def singular_point(self, joint: int, a: float, b: float) -> SwitchingPoint | None:
        """The singular point of ``joint`` in [a, b] (None where its limiting acceleration is
        0/0 too); with a table computed by one compiled kernel in the arithmetic of the exact
        path's steps (the same point bitwise)."""
        s_star = self._singular_root(joint, a, b)
        step = self.singular_step
        arcs = self._singular_arcs(joint, s_star)
        if arcs is None:
            return None
        sd, accel, b_left, accel_left, b_right, accel_right = arcs
        bridge = KnotCurve(np.array([s_star - step, s_star, s_star + step]), np.array([b_left, sd**2, b_right]),
                           2.0 * np.array([accel_left, accel]), 2.0 * np.array([accel, accel_right]))
        return SwitchingPoint(s_star, sd, PointKind.SINGULAR, backward_start=(s_star - step, math.sqrt(b_left)),
                              forward_start=(s_star + step, math.sqrt(b_right)), bridge=bridge)

    def _singular_arcs(self, joint: int, s_star: float) -> tuple[float, float, float, float, float, float] | None:
        """At the singular point s* of ``joint``: (ṡ*, s̈*, and b = ṡ² and s̈ at the starts of the
        braking arc, s* − step, and of the accelerating arc, s* + step), by one compiled kernel;
        None where the limiting acceleration is 0/0 too."""
        from toppbench.methods.phase_plane.kernels import singular as singular_kernels

        code, values = singular_kernels.singular_arcs(*self._compiled_table, joint, s_star, self.singular_step,
                                                      START_XTOL, START_RTOL, singular_kernels.EXPONENTS)
        if code == singular_kernels.SINGULAR_DEGENERATE:
            return None
        if code != singular_kernels.BRENT_CONVERGED:
            singular_kernels.raise_for(code, f"the arcs' starts at the singular point s={s_star}")
        sd, accel, _, b_left, accel_left, b_right, accel_right = values.tolist()
        return sd, accel, b_left, accel_left, b_right, accel_right

    @functools.cached_property
    def _singular_roots(self) -> dict[tuple[int, float, float], float]:
        """s* of (joint, a, b): the zero of m_joint in the grid interval [a, b], kept once found
        (singular_joints, _hidden_singular_points and singular_point all ask for it)."""
        return {}

    @functools.cached_property
    def _inertia_sign_changes(self) -> np.ndarray:
        """The grid intervals (mask, shape (N,)) where some m_j changes sign."""
        inertia = self.rows(self.s).acceleration  # (N + 1, rows)
        return np.any(np.sign(inertia[:-1]) != np.sign(inertia[1:]), axis=1)

    @functools.cached_property
    def _grid_singular_joints(self) -> dict[tuple[float, float], tuple[int, list[int]]]:
        """With a table: :meth:`singular_joints` of every grid interval (a, b) where some m_j
        changes sign, all in one compiled call the first time one is asked for (each costs less
        than the call), as (outcome of its root findings, joints); their s* go to _singular_roots."""
        from toppbench.methods.phase_plane.kernels import singular as singular_kernels

        intervals = np.flatnonzero(self._inertia_sign_changes)
        lows, highs = self.s[intervals], self.s[intervals + 1]
        codes, roots, kept = singular_kernels.singular_joints_on(
            *self._compiled_table, lows, highs, ROOT_XTOL, singular_kernels.BRENT_RTOL_DEFAULT,
            singular_kernels.BRENT_MAXITER_DEFAULT)
        return {(a, b): self._keep_singular_roots(a, b, code, interval_roots, interval_kept)
                for a, b, code, interval_roots, interval_kept in zip(lows.tolist(), highs.tolist(), codes.tolist(),
                                                                    roots.tolist(), kept.tolist())}

    def _keep_singular_roots(self, a: float, b: float, code: int, roots: list[float],
                             kept: list[bool]) -> tuple[int, list[int]]:
        """Keep the s* (NaN: m_j keeps its sign) of one interval's compiled search; (code, joints kept)."""
        for j, root in enumerate(roots):
            if not math.isnan(root):
                self._singular_roots[(j, a, b)] = root
        return code, [j for j, bounds in enumerate(kept) if bounds]

    @functools.cached_property
    def _compiled_table(self) -> tuple:
        """The table's arrays and sizes and the limits (R,), as the compiled kernels take them."""
        table = self.table
        return (table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient, table.rows,
                table.dof, np.ascontiguousarray(self.limit, dtype=float))

    def _singular_root(self, joint: int, a: float, b: float) -> float:
        """s*: the zero of m_joint in [a, b] by Brent's method to ROOT_XTOL, found once per
        interval (:meth:`_inertia_root`)."""
        key = (joint, float(a), float(b))
        if key not in self._singular_roots:
            self._singular_roots[key] = float(self._inertia_root(joint, float(a), float(b)))
        return self._singular_roots[key]

    def _inertia_root(self, joint: int, a: float, b: float) -> float:
        """The zero of m_joint in [a, b] to ROOT_XTOL, compiled on the table (scipy's brentq
        iterates, bitwise). Raises as brentq does."""
        from toppbench.methods.phase_plane.kernels import singular as singular_kernels

        table = self.table
        code, root = singular_kernels.column_root(table.breakpoints, table.mid, table.half, table.coefficients,
                                                  joint, a, b, ROOT_XTOL, singular_kernels.BRENT_RTOL_DEFAULT,
                                                  singular_kernels.BRENT_MAXITER_DEFAULT)
        if code != singular_kernels.BRENT_CONVERGED:
            singular_kernels.raise_for(code, f"the zero of inertia term {joint} in [{a}, {b}]")
        return root

    def _switch_root(self, a: float, b: float) -> float:
        """The zero of Δ in [a, b] by Brent's method to TANGENT_XTOL: compiled on the table
        (scipy's brentq iterates on :meth:`_switch_function_at`, bitwise). Raises as brentq
        does (ValueError where Δ keeps its sign or is NaN)."""
        from toppbench.methods.phase_plane.kernels import singular as singular_kernels

        code, root = singular_kernels.switch_root(*self._compiled_table, SWITCH_STEP, float(a), float(b), TANGENT_XTOL,
                                                  singular_kernels.BRENT_RTOL_DEFAULT,
                                                  singular_kernels.BRENT_MAXITER_DEFAULT)
        if code != singular_kernels.BRENT_CONVERGED:
            singular_kernels.raise_for(code, f"the zero of the switch function in [{a}, {b}]")
        return root

    def _switch_function_at(self):
        """Δ at one s as a function of a float (for root finding): the compiled kernel called
        directly on the table."""
        return self.table.switch_function_at(self.limit, SWITCH_STEP)

    def screened_switch_function(self, safety: float = 4.0) -> np.ndarray:
        """Δ on the grid (N,), NaN where the MVC is infinite, with the sign of :meth:`switch_function`.

        Only the signs of Δ on the grid decide where to look for a switching point. Δ from the
        grid's own MVC (central differences of spacing h instead of ``step``) differs from the
        exact one by the central difference's error, about h² |ṡ_mvc⁽³⁾|/6; a bound for it is
        ``safety`` × the largest |second difference|/h of the MVC at a point and its neighbours
        (h |ṡ_mvc″| >> h² |ṡ_mvc⁽³⁾| except at an inflection, where a neighbour's curvature
        takes over; at a kink or a drop the second difference is as large as the slope's jump).
        Where |Δ| is under that bound, at a sign change of Δ, next to an infinite MVC and at the
        grid's ends, and at the neighbours of all these, Δ is the exact :meth:`switch_function`;
        elsewhere the two cannot differ in sign, and the cheap value stands.
        """
        s, mvc = self.s, self.mvc
        if not np.any(np.isfinite(mvc)):
            return np.full(s.size, np.nan)
        delta, exact = self._screened(safety)
        if np.any(exact):
            delta[exact] = self.switch_function(s[exact], mvc=mvc[exact])
        return delta

    def _screened(self, safety: float) -> tuple[np.ndarray, np.ndarray]:
        """The grid part of :meth:`screened_switch_function` by the engine's kernel, in the
        arithmetic of :meth:`_screened_grid`."""
        if self.s.size < 3:
            return self._screened_grid(safety)
        return self.table.screened_switch_function(self.s, self.limit, self.mvc, safety)

    def _screened_grid(self, safety: float) -> tuple[np.ndarray, np.ndarray]:
        """The grid part of :meth:`screened_switch_function` in NumPy: (Δ from the grid's own
        MVC, NaN where it is infinite; the points whose Δ must be the exact one). Shapes (N,)."""
        s, mvc = self.s, self.mvc
        finite = np.isfinite(mvc)
        delta = np.full(s.size, np.nan)
        exact = np.ones(s.size, dtype=bool)
        if s.size >= 3:
            safe = np.where(finite, mvc, 0.0)
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                slope = np.gradient(safe, s)
                accel = self._mvc_acceleration(s, safe)
                coarse = accel / safe - slope
                curvature = np.full(s.size, np.inf)  # one-sided differences at the ends: exact there
                curvature[1:-1] = np.abs(safe[2:] - 2.0 * safe[1:-1] + safe[:-2]) / np.diff(s)[:-1]
                bound = safety * np.maximum(curvature, np.maximum(np.roll(curvature, 1), np.roll(curvature, -1)))
                bound += 1e-6 * (np.abs(accel / safe) + np.abs(slope))  # the exact Δ's own round-off
                suspect = ~finite | ~np.isfinite(coarse) | ~(np.abs(coarse) > bound)
            sign = np.sign(np.where(np.isfinite(coarse), coarse, 0.0))
            change = sign[:-1] != sign[1:]
            suspect[:-1] |= change
            suspect[1:] |= change
            suspect[[0, -1]] = True
            exact = suspect | np.roll(suspect, 1) | np.roll(suspect, -1)
            delta = np.where(finite, coarse, np.nan)
        return delta, exact & finite

    def switching_points(self) -> list[SwitchingPoint]:
        """Every candidate switching point, in increasing s."""
        return list(self.iter_switching_points())

    def iter_switching_points(self) -> Iterator[SwitchingPoint]:
        """The candidate switching points in increasing s, each grid interval refined only when
        the points before it are taken: a solve seldom needs them all (see :class:`LazyList`)."""
        s, mvc = self.s, self.mvc
        finite = np.isfinite(mvc)
        delta = self.screened_switch_function()
        points: list[SwitchingPoint] = []
        if self.problem.robot.velocity_limit is not None:
            points += self._velocity_cap_points()
        # The grid intervals [s_k, s_k+1] that hold a candidate, screened on the whole grid at once
        # (none next to a floor of the admissible speeds, where Δ is undefined).
        both = finite[:-1] & finite[1:] & ~self.floor[:-1] & ~self.floor[1:]
        with np.errstate(invalid="ignore"):
            jump = mvc[1:] - mvc[:-1]
            before = np.abs(mvc[:-1] - mvc[np.maximum(np.arange(s.size - 1) - 1, 0)])
            # A drop of the MVC, or Δ turning from > 0 to <= 0. The MVC can jump only where
            # Coulomb friction changes sign: elsewhere a steep stretch is no drop (it is a V at a
            # singular point or a narrow peak), and its grid node no switching point.
            drop = (both & self._coulomb_reversals & (np.abs(jump) > 0.05 * np.maximum(mvc[:-1], mvc[1:]))
                    & (np.abs(jump) > 10 * before))
            turn = both & ~drop & (delta[:-1] > 0.0) & (delta[1:] <= 0.0)
        hidden = self._hidden_singular_intervals(both & ~drop & ~turn)
        for k in (int(k) for k in np.flatnonzero(drop | turn | hidden)):
            a, b = s[k], s[k + 1]
            # The points of this interval and of every later one lie at s >= a: those found so far
            # up to a come first (in the order a stable sort of all of them gives).
            ready = [point for point in points if point.s <= a]
            if ready:
                points = [point for point in points if point.s > a]
                yield from sorted(ready, key=lambda point: point.s)
            if hidden[k]:
                points += self._hidden_singular_points(a, b)
                continue
            if drop[k] and self._inertia_sign_changes[k]:
                # The steep side of a V of the MVC at a singular point looks like a drop on the
                # grid (the MVC changes by more than 5 % within one interval): where a singular
                # point is there, it is the switching point, and the grid node is none (arcs
                # leaving it cross the MVC).
                singular = self._singular_candidates(a, b)
                if singular:
                    points += singular
                    continue
            if drop[k]:
                # The lower side of the drop is where the motion must pass.
                lower_s = b if jump[k] < 0 else a
                sd = float(min(mvc[k], mvc[k + 1]))
                points.append(SwitchingPoint(lower_s, sd, PointKind.DISCONTINUITY, (lower_s, sd), (lower_s, sd)))
                continue
            singular = self._singular_candidates(a, b)
            if singular is not None:
                points += singular
                continue
            waypoint = self._waypoint_kink(a, b)
            if waypoint is not None:
                sd = float(self.at(waypoint)[0])
                points.append(SwitchingPoint(waypoint, sd, PointKind.TANGENT, (waypoint, sd), (waypoint, sd)))
                continue
            try:
                s_c = self._switch_root(a, b)
            except ValueError:
                s_c = a if abs(delta[k]) < abs(delta[k + 1]) else b
            sd = float(self.at(s_c)[0])
            points.append(SwitchingPoint(s_c, sd, PointKind.TANGENT, (s_c, sd), (s_c, sd)))
        yield from sorted(points, key=lambda point: point.s)

    def _singular_candidates(self, a: float, b: float) -> list[SwitchingPoint] | None:
        """The singular points in the grid interval [a, b] and the tangent points beside them;
        None where no m_j that bounds the MVC changes sign there."""
        joints = self.singular_joints(a, b)
        if not joints:
            return None
        singular = clear_of_neighbours([point for point in (self.singular_point(j, a, b) for j in joints)
                                        if point is not None], self.singular_step)
        if not singular:
            return []
        # Δ jumps at s* (the MVC has a kink there) and may keep its sign across it: the turn of Δ
        # that the grid saw is then a tangent point beside s*, in the same grid interval, and the
        # arcs must leave from there.
        return singular + self._tangent_points_beside([point.s for point in singular], a, b)

    @functools.cached_property
    def _coulomb_reversals(self) -> np.ndarray:
        """The grid intervals (mask, shape (N,)) where a joint with Coulomb friction may reverse
        (its dq/ds changes sign, or vanishes at an end): the only places the MVC can jump."""
        joints = np.flatnonzero(self.problem.robot.coulomb_friction != 0.0)
        if joints.size == 0:
            return np.zeros(self.s.size - 1, dtype=bool)
        sign = np.sign(self.problem.path.dq_ds(self.s)[:, joints])
        return np.any(sign[:-1] != sign[1:], axis=1)

    def turns_after(self, s_from: float, intervals: int = FINE_INTERVALS,
                    samples: int = FINE_SAMPLES) -> list[SwitchingPoint]:
        """The tangent points on (s_from, s_from + ``intervals`` grid intervals], in increasing s:
        where Δ, sampled ``samples`` times there, turns from + to − (at a waypoint if one is
        there, else at Δ's root). A grid interval with three sign changes of Δ shows the grid one
        (and its root finding finds one of them): a forward branch that reaches the MVC at the
        first turns here needs the third."""
        return self._turns_on(s_from, min(s_from + intervals * (self.s[1] - self.s[0]), 1.0), samples)

    def turns_before(self, s_to: float, intervals: int = FINE_INTERVALS,
                     samples: int = FINE_SAMPLES) -> list[SwitchingPoint]:
        """The tangent points on (s_to − ``intervals`` grid intervals, s_to], in increasing s (Δ
        sampled ``samples`` times, as :meth:`turns_after`).

        Where a braking arc from a tangent point runs into the MVC at s_to a little before it, Δ
        is < 0 there (the MVC falls, going back, faster than the arc): the turn from + to − where
        that stretch begins is a switching point the grid missed. A row change of the MVC (a
        kink, where Δ jumps back to +) can hide it inside a grid interval whose nodes are both +.
        """
        return self._turns_on(max(s_to - intervals * (self.s[1] - self.s[0]), 0.0), s_to, samples)

    def _turns_on(self, s_from: float, s_to: float, samples: int) -> list[SwitchingPoint]:
        """The tangent points on (s_from, s_to] where Δ, sampled ``samples`` times, turns from + to
        −, in increasing s."""
        if not s_to > s_from:
            return []
        s = np.linspace(s_from, s_to, samples + 1)
        with np.errstate(invalid="ignore", divide="ignore"):
            # With the MVC known where it may be 0 (no admissible speed): Δ is NaN there.
            delta = self.switch_function(s, mvc=self._mvc(s) if np.any(self.floor) else None)
        out = []
        for k in np.flatnonzero((delta[:-1] > 0.0) & (delta[1:] <= 0.0)):
            a, b = float(s[k]), float(s[k + 1])
            s_c = self._waypoint_kink(a, b)
            if s_c is None:
                try:
                    s_c = self._switch_root(a, b) if delta[k + 1] < 0.0 else b
                except ValueError:
                    s_c = b
            sd = float(self.at(s_c)[0])
            if math.isfinite(sd):
                out.append(SwitchingPoint(s_c, sd, PointKind.TANGENT, (s_c, sd), (s_c, sd)))
        return out

    def turns_next_to(self, singular: SwitchingPoint) -> list[SwitchingPoint]:
        """The tangent points within 2 × ``singular_step`` of a singular point s*, inside the
        margin :meth:`_tangent_points_beside` keeps, down to 2 × SWITCH_STEP from s* (where Δ's
        central differences straddle the kink there), in increasing s.

        Where the MVC on one side of s* runs along the singular joint's own limiting curve, Δ is
        nearly 0 there and may turn from + to − a singular step or so before s*: the arc leaving
        s* from that side starts where Δ < 0, and leaves the MVC on the wrong side (it stops at
        its start); the switching point is that turn, and the profile passes s* below the MVC.
        """
        step = 2.0 * self.singular_step
        return self._tangent_points_beside([singular.s], singular.s - step, singular.s + step, 2.0 * SWITCH_STEP)

    def turns_beside_hidden(self, s_from: float) -> list[SwitchingPoint]:
        """The tangent points beside the singular points of the hidden-singular intervals looked at
        so far (:meth:`_hidden_singular_points`) that end after ``s_from``, in increasing s.

        Inside such an interval Δ may turn from + to − beside s* and jump back to + at s* (both
        nodes +, no turn across s*, so the singular point is dropped): that turn is a switching
        point the grid does not show. A fallback of the loop (where no other candidate yields a
        braking arc), so that the search costs nothing where it is not needed.
        """
        out = []
        for a, b in self.hidden_intervals:
            if b <= s_from:
                continue
            roots = [self._singular_root(joint, a, b) for joint in self.singular_joints(a, b)]
            if roots:
                out += self._tangent_points_beside(roots, a, b)
        return sorted(out, key=lambda point: point.s)

    def _hidden_singular_intervals(self, screened: np.ndarray) -> np.ndarray:
        """The grid intervals (mask, shape (N,)) among ``screened`` where some m_j changes sign:
        they may hold a singular point whose turn of Δ the grid cannot see (see
        :meth:`_hidden_singular_points`)."""
        return screened & self._inertia_sign_changes

    def _hidden_singular_points(self, a: float, b: float) -> list[SwitchingPoint]:
        """The singular points in the grid interval [a, b] whose turn of Δ the grid cannot see:
        Δ jumps at s*, and it may turn from + to − there and be + again at the interval's far
        node (the MVC dips in a V narrower than the grid's spacing). They are found by the sign
        change of m_j, which the grid does see, and kept where Δ turns from + to − across s* (at
        ``2 × singular_step`` from it, beyond the arcs' starts). The interval is kept for
        :meth:`turns_beside_hidden`."""
        margin = 2.0 * self.singular_step
        self.hidden_intervals.append((a, b))
        joints = self.singular_joints(a, b)
        # Where s* is (the root singular_point finds too) decides; the arcs' starts, which cost
        # root findings of their own, only for the points kept.
        roots = [self._singular_root(joint, a, b) for joint in joints]
        turns = self._switch_turns(roots, margin) if joints else []
        out = []
        for joint, turn in zip(joints, turns):
            if not turn:
                continue
            point = self.singular_point(joint, a, b)
            if point is not None:
                out.append(point)
        return clear_of_neighbours(out, self.singular_step)

    def _switch_turns(self, roots: list[float], margin: float) -> list[bool]:
        """Whether Δ turns from + to − across each s* of ``roots``, at ``margin`` from it (compiled)."""
        from toppbench.methods.phase_plane.kernels import singular as singular_kernels

        return singular_kernels.switch_turns(*self._compiled_table, SWITCH_STEP, np.array(roots), margin).tolist()

    def _tangent_points_beside(self, singular: list[float], a: float, b: float,
                               margin: float | None = None) -> list[SwitchingPoint]:
        """The tangent points in [a, b] beside its singular points s*: where Δ turns from + to −
        (at a waypoint if one is there) on a stretch between them (and the interval's ends) that keeps
        ``margin`` (default ε = 2 × ``singular_step``) from each (beyond the arcs' starts, so that Δ's
        central differences do not straddle the kink of the MVC at s*)."""
        function = self._switch_function_at()
        margin = 2.0 * self.singular_step if margin is None else margin
        cuts = sorted(singular)
        out = []
        for low, high in zip([a] + [x + margin for x in cuts], [x - margin for x in cuts] + [b]):
            if not high > low:
                continue
            at_low, at_high = function(low), function(high)
            if not (at_low > 0.0 >= at_high):
                continue
            # A waypoint beside s* is where Δ turns (see _waypoint_kink); Δ's root, smeared by its
            # central differences, would be up to their step before it, where the arcs leave on
            # the wrong row.
            s_c = self._waypoint_kink(low, high)
            if s_c is None:
                try:
                    s_c = self._switch_root(low, high) if at_high < 0.0 else high
                except ValueError:  # Δ undefined (NaN: the MVC 0) inside: no tangent point there
                    continue
            sd = float(self.at(s_c)[0])
            out.append(SwitchingPoint(s_c, sd, PointKind.TANGENT, (s_c, sd), (s_c, sd)))
        return out

    def _waypoint_kink(self, a: float, b: float) -> float | None:
        """A breakpoint of the table in [a, b] across which Δ turns from + to −, else None.

        At a waypoint the third derivative of q jumps, so the MVC of acceleration (and torque)
        rows has a kink there; Δ from central differences smears it over their step, and its
        root would sit up to that step beside the waypoint, where the arcs leave on the wrong row.
        """
        h = 1e-9
        for x in self.table.breakpoints[(self.table.breakpoints >= a) & (self.table.breakpoints <= b)]:
            if not 0.0 < x < 1.0:
                continue
            left, right = self.switch_function(np.array([x - 2.0 * h, x + 2.0 * h]), step=h)
            if left > 0.0 >= right:
                return float(x)
        return None

    def _velocity_cap_points(self) -> list[SwitchingPoint]:
        """Where the velocity cap bounds the MVC and becomes rideable again: the s̈ = c c' it
        needs rises through the lower bound L. A braking arc can end there on the cap (just
        before, the cap falls faster than the arm can brake). Also where the falling cap becomes
        the MVC (a kink of the MVC, the torque and acceleration rows' MVC rising under it before)
        and is rideable from there: braking arcs leave the rows' MVC before it downwards."""
        s = with_cap_kinks(self.problem, self.s)
        cap, required, lower, _ = cap_accelerations(self.problem, s, self.rows)
        on_cap = np.isfinite(cap) & (cap <= self.at(s) * (1.0 + 1e-9))
        margin = required - lower
        out = []
        def gap(x: float) -> float:
            _, need, low, _ = cap_accelerations(self.problem, np.array([x]), self.rows)
            return float(need[0] - low[0])

        def entry_gap(x: float) -> float:
            # < 0 before the cap is the MVC (the rows' s̈ interval at ṡ = c closed) or rideable.
            _, need, low, up = cap_accelerations(self.problem, np.array([x]), self.rows)
            return float(min(need[0] - low[0], up[0] - low[0]))

        for k in range(s.size - 1):
            enters = not on_cap[k] and on_cap[k + 1] and np.isfinite(cap[k]) and margin[k + 1] >= 0.0
            if enters and entry_gap(s[k]) < 0.0:
                s_v = brentq(entry_gap, s[k], s[k + 1], xtol=1e-15) if entry_gap(s[k + 1]) > 0.0 else s[k + 1]
                sd = float(velocity_cap(self.problem, np.array([s_v]))[0])
                out.append(SwitchingPoint(float(s_v), sd, PointKind.VELOCITY_CAP, (float(s_v), sd), (float(s_v), sd)))
            if on_cap[k] and on_cap[k + 1] and margin[k] < 0.0 <= margin[k + 1]:
                # The braking arc and the slide leave the point with the same s̈ only at the root.
                s_v = brentq(gap, s[k], s[k + 1], xtol=1e-15) if margin[k + 1] > 0.0 else s[k + 1]
                sd = float(velocity_cap(self.problem, np.array([s_v]))[0])
                out.append(SwitchingPoint(float(s_v), sd, PointKind.VELOCITY_CAP, (float(s_v), sd), (float(s_v), sd)))
        return out




def clear_of_neighbours(singular: list[SwitchingPoint], step: float) -> list[SwitchingPoint]:
    """The singular points of ``singular`` whose arcs' span (``step`` on either side) holds no
    other of them with a lower ṡ*.

    Where the path nearly stops (dq/ds nearly 0: on a 2-dof arm both m_j vanish within 1e-7) the
    singular points of several joints lie closer than the arcs' step, each at the bottom of a V
    of the MVC. The bridge of one is near its own ṡ* all along its span, above the MVC at a lower
    neighbour's s*: it is no switching point; the lowest one's bridge passes under them all.
    """
    return [point for point in singular
            if not any(other is not point and abs(other.s - point.s) <= step
                       and other.path_velocity < point.path_velocity for other in singular)]


def with_stops(points: Iterable[SwitchingPoint], stops: list[SwitchingPoint],
               grid: np.ndarray) -> Iterator[SwitchingPoint]:
    """The switching points of the MVC grid (in increasing s) with the path's stops in their
    place: the grid's points within two grid intervals of a stop are artefacts of it (every
    m_j, and the MVC with them, degenerate there) and are dropped. In increasing s (a grid
    point before a stop at the same s), read from ``points`` only as far as needed."""
    if not stops:
        return iter(points)
    spacing = 2.0 * float(np.max(np.diff(grid)))
    kept = (p for p in points if all(abs(p.s - stop.s) > spacing for stop in stops))
    return heapq.merge(kept, sorted(stops, key=lambda point: point.s), key=lambda point: point.s)


class LazyList:
    """A sequence read from an iterator only as far as it is iterated, and kept: every loop
    over it sees the same items, and the iterator's work for items no loop reaches is never done."""

    def __init__(self, items: Iterable) -> None:
        self._source = iter(items)
        self._items: list = []

    def __iter__(self) -> Iterator:
        index = 0
        while True:
            if index == len(self._items):
                try:
                    self._items.append(next(self._source))
                except StopIteration:
                    return
            yield self._items[index]
            index += 1

