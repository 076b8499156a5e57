"""A problem's path reparametrised s = σ(u), so that a uniform grid in u is graded towards the
ends and holds the path's stops.

The time-optimal parameterization does not depend on how the path is parameterized: the same
joint motion q(t) is a profile of q(σ(u)) for every increasing σ, with the same duration. A
grid method solving the reparametrised problem on a uniform grid in u therefore solves the
original one on the grid σ(u_k), whose spacing is h σ'(u_k).

With joint velocity limits the optimal profile of a rest-to-rest path typically reaches its
velocity cap within a short boundary layer at each end (the acceleration phase, far shorter
than the path: its length in s is ~ v² / (2 a) against the joint excursion), and a grid coarser
than the layer loses time of the order of its first interval: measured on ur3 with velocity
and acceleration limits, casadi-highs T(N) − T* halved with each doubling of N up to N = 1600
(first order) and fell faster only beyond N = 3200. The grading

    g(u) = u − β sin(2π u) / (2π),   g'(u) = 1 − β cos(2π u)

is analytic (the transcription's error expansion keeps its smooth form), increasing for
0 <= β < 1, and spaces the grid (1 − β) times finer at both ends and (1 + β) times coarser at
the middle.

A stop inside the path (dq/ds = 0, d²q/ds² jumps) must be a gridpoint of every grid for the
first-order expansion of the reference rule to hold (off the grid the error depends on where
the stop falls in its interval, which changes with N). So σ = P ∘ g with P piecewise linear
through (g(k_j / M), s_j), 0 and 1: the stop s_j lies at u = k_j / M, a gridpoint of every grid
that M divides, k_j the nearest such point to g⁻¹(s_j). P bends only at the stops, where
dq/ds = 0 makes dq/du = 0 on both sides; d²q/du² jumps there as d²q/ds² already does.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from toppbench.robots.path import Path
from toppbench.robots.problem import PathProblem

_TABLE = 100_001
"""Samples of g on [0, 1] for inverting it."""


def _grading(u: np.ndarray, beta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """g(u), g'(u), g''(u) of the module docstring, each of u's shape."""
    angle = 2.0 * np.pi * u
    return u - beta * np.sin(angle) / (2.0 * np.pi), 1.0 - beta * np.cos(angle), 2.0 * np.pi * beta * np.sin(angle)


class GradedPath:
    """``path`` at s = σ(u) = P(g(u)) (see the module docstring); a :class:`toppbench.robots.path.Path` in u.

    Parameters
    ----------
    path
        The original path q(s).
    grading
        β in [0, 1): the grid spacing at the ends is (1 − β) times the uniform one.
    stops
        Shape (m,): the s of the stops inside the path to put on gridpoints, increasing.
    grid
        M: the stops lie at multiples of 1/M in u (a gridpoint of every grid that M divides).

    Raises
    ------
    ValueError
        ``grading`` outside [0, 1), or two stops nearer than one interval of ``grid``.
    """

    def __init__(self, path: Path, grading: float, stops: Sequence[float] = (), grid: int = 1) -> None:
        if not 0.0 <= grading < 1.0:
            raise ValueError(f"grading must be in [0, 1), got {grading!r}")
        self.path = path
        self.grading = float(grading)
        self.dof = path.dof
        table = np.linspace(0.0, 1.0, _TABLE)
        inverse = np.interp(np.asarray(stops, dtype=float), _grading(table, self.grading)[0], table)
        steps = np.round(inverse * grid).astype(int)
        if np.any(np.diff(np.concatenate(([0], steps, [grid]))) < 1):
            raise ValueError(f"stops {list(stops)} are nearer than one interval of a grid of {grid}")
        # P's breakpoints: (g(u_j), s_j) with the path's ends.
        self.graded_breaks = np.concatenate(([0.0], _grading(steps / grid, self.grading)[0], [1.0]))
        self.path_breaks = np.concatenate(([0.0], np.asarray(stops, dtype=float), [1.0]))

    def position(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """σ(u), σ'(u), σ''(u), each of shape (N,); σ clipped to [0, 1] against round-off."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        w, slope, bend = _grading(u, self.grading)
        piece = np.clip(np.searchsorted(self.graded_breaks, w, side="right") - 1, 0, self.graded_breaks.size - 2)
        stretch = np.diff(self.path_breaks)[piece] / np.diff(self.graded_breaks)[piece]
        s = self.path_breaks[piece] + stretch * (w - self.graded_breaks[piece])
        return np.clip(s, 0.0, 1.0), stretch * slope, stretch * bend

    def q(self, u: np.ndarray) -> np.ndarray:
        """Joint positions q(σ(u)). Shape (N, n)."""
        return self.path.q(self.position(u)[0])

    def dq_ds(self, u: np.ndarray) -> np.ndarray:
        """dq/du = q'(σ) σ'. Shape (N, n)."""
        s, slope, _ = self.position(u)
        return self.path.dq_ds(s) * slope[:, None]

    def d2q_ds2(self, u: np.ndarray) -> np.ndarray:
        """d²q/du² = q''(σ) σ'² + q'(σ) σ''. Shape (N, n)."""
        s, slope, bend = self.position(u)
        return self.path.d2q_ds2(s) * slope[:, None] ** 2 + self.path.dq_ds(s) * bend[:, None]


def graded_problem(problem: PathProblem, grading: float, stops: Sequence[float] = (), grid: int = 1) -> PathProblem:
    """The same problem on :class:`GradedPath` (boundary path speeds divided by σ' there)."""
    path = GradedPath(problem.path, grading, stops, grid)
    _, slope, _ = path.position(np.array([0.0, 1.0]))
    return PathProblem(problem.name, problem.robot, path, problem.start_path_speed / slope[0],
                       problem.end_path_speed / slope[1])
