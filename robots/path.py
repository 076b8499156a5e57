"""Joint-space geometric paths q(s), s in [0, 1]."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from scipy.interpolate import CubicSpline, PPoly


@runtime_checkable
class Path(Protocol):
    """A joint-space path parameterized by s in [0, 1], C² except at its stops.

    A stop is a point where the path comes to a standstill: dq/ds = 0 on every joint, where
    d²q/ds² may jump (a robot passes it at rest in joint space, whatever its path speed ṡ).
    Every method takes ``s`` of shape (N,) and returns shape (N, n).
    """

    dof: int

    def q(self, s: np.ndarray) -> np.ndarray:
        """Joint positions. Shape (N, n)."""

    def dq_ds(self, s: np.ndarray) -> np.ndarray:
        """Path tangent dq/ds. Shape (N, n)."""

    def d2q_ds2(self, s: np.ndarray) -> np.ndarray:
        """Path curvature d²q/ds². Shape (N, n)."""


class SplinePath:
    """Cubic spline through waypoints with knots uniform on [0, 1] (not-a-knot ends).

    Two waypoints give the straight line between them; three give the parabola through them
    (SciPy's not-a-knot rule for so few points).

    A waypoint listed twice in a row is a stop: the path comes to rest there (dq/ds = 0 on every
    joint, d²q/ds² may jump). The repeated waypoint counts once for the knots (uniform over
    the waypoints without their repeats), and the spline is split there into pieces, each a
    cubic spline with a clamped end (zero slope) at a stop and not-a-knot at the path's own
    ends; a piece of two waypoints with one stop is the parabola with zero slope at the stop.
    Without a repeated waypoint the spline is the single not-a-knot spline through them all.

    Parameters
    ----------
    waypoints
        Shape (k, n), k >= 2, at least two of them different.

    Attributes
    ----------
    knots
        Shape (p + 1,): the s of every distinct waypoint; the path is smooth between them.
    stops
        Shape (m,): the s of the repeated waypoints (an end too, when it is repeated), increasing.
    """

    def __init__(self, waypoints: np.ndarray) -> None:
        waypoints = np.array(waypoints, dtype=float)
        if waypoints.ndim != 2 or waypoints.shape[0] < 2:
            raise ValueError("waypoints must have shape (k, n) with k >= 2")
        self.waypoints = waypoints
        self.waypoints.setflags(write=False)
        self.dof = waypoints.shape[1]
        repeated = np.all(waypoints[1:] == waypoints[:-1], axis=1)
        distinct = waypoints[np.concatenate(([True], ~repeated))]
        if distinct.shape[0] < 2:
            raise ValueError("waypoints must not all be equal (a zero-length path)")
        # Index (among the distinct waypoints) of every stop: a waypoint followed by its repeat.
        stop_index = np.unique(np.cumsum(np.concatenate(([True], ~repeated)))[1:][repeated] - 1)
        self.knots = np.linspace(0.0, 1.0, distinct.shape[0])
        self.stops = self.knots[stop_index]
        for array in (self.knots, self.stops):
            array.setflags(write=False)
        if stop_index.size == 0:
            self._spline = CubicSpline(self.knots, distinct, bc_type="not-a-knot", axis=0)
        else:
            self._spline = _stopping_spline(self.knots, distinct, stop_index)
        self._tangent = self._spline.derivative(1)
        self._curvature = self._spline.derivative(2)

    def q(self, s: np.ndarray) -> np.ndarray:
        return self._spline(np.atleast_1d(np.asarray(s, dtype=float)))

    def dq_ds(self, s: np.ndarray) -> np.ndarray:
        return self._tangent(np.atleast_1d(np.asarray(s, dtype=float)))

    def d2q_ds2(self, s: np.ndarray) -> np.ndarray:
        return self._curvature(np.atleast_1d(np.asarray(s, dtype=float)))

    def length(self, samples: int = 2001) -> float:
        """Arc length in joint space (Euclidean norm of dq/ds, trapezoidal rule)."""
        s = np.linspace(0.0, 1.0, samples)
        return float(np.trapezoid(np.linalg.norm(self.dq_ds(s), axis=1), s))


def _stopping_spline(knots: np.ndarray, points: np.ndarray, stop_index: np.ndarray) -> PPoly:
    """One piecewise cubic through ``points`` (k, n) at ``knots`` (k,), split at the knots
    ``stop_index`` into splines with zero slope there (clamped) and not-a-knot at the ends."""
    zero = np.zeros(points.shape[1])
    bounds = np.unique(np.concatenate(([0], stop_index, [points.shape[0] - 1])))
    coefficients = []
    for first, last in zip(bounds[:-1], bounds[1:]):
        x, y = knots[first: last + 1], points[first: last + 1]
        clamped = (first in stop_index, last in stop_index)
        if x.size == 2 and clamped[0] != clamped[1]:
            # The parabola with zero slope at the stop (a cubic has no not-a-knot rule on two points).
            h, rise = x[1] - x[0], y[1] - y[0]
            linear = zero if clamped[0] else 2.0 * rise / h
            quadratic = rise / h**2 if clamped[0] else -rise / h**2
            coefficients.append(np.stack((zero, quadratic, linear, y[0]))[:, None, :])
            continue
        ends = tuple((1, zero) if flag else "not-a-knot" for flag in clamped)
        coefficients.append(CubicSpline(x, y, bc_type=ends, axis=0).c)
    return PPoly(np.concatenate(coefficients, axis=1), knots)


def random_waypoints(
    lower: np.ndarray, upper: np.ndarray, seed: int, count: int, range_fraction: float = 0.5
) -> np.ndarray:
    """Waypoints drawn uniformly inside a centred fraction of the joint range.

    Each joint j is drawn from ``centre_j ± range_fraction * (upper_j - lower_j) / 2`` with
    ``numpy.random.default_rng(seed)``, so the same seed always gives the same path.

    Returns
    -------
    np.ndarray
        Shape (count, n).
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    rng = np.random.default_rng(seed)
    centre = (lower + upper) / 2.0
    half = range_fraction * (upper - lower) / 2.0
    return centre + half * rng.uniform(-1.0, 1.0, size=(count, lower.size))
