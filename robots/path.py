"""Joint-space geometric paths q(s), s in [0, 1]."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from scipy.interpolate import CubicSpline


@runtime_checkable
class Path(Protocol):
    """A C² joint-space path parameterized by s in [0, 1].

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

    Parameters
    ----------
    waypoints
        Shape (k, n), k >= 2.
    """

    def __init__(self, waypoints: np.ndarray) -> None:
        waypoints = np.array(waypoints, dtype=float)
        if waypoints.ndim != 2 or waypoints.shape[0] < 2:
            raise ValueError("waypoints must have shape (k, n) with k >= 2")
        self.waypoints = waypoints
        self.waypoints.setflags(write=False)
        self.dof = waypoints.shape[1]
        knots = np.linspace(0.0, 1.0, waypoints.shape[0])
        self._spline = CubicSpline(knots, waypoints, bc_type="not-a-knot", axis=0)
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
