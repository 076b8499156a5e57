"""A problem's path reparametrised s = σ(u), so that a uniform grid in u is graded towards the ends.

The time-optimal parameterization does not depend on how the path is parameterized: the same
joint motion q(t) is a profile of q(σ(u)) for every smooth increasing σ, with the same duration.
A grid method solving the reparametrised problem on a uniform grid in u therefore solves the
original one on the grid σ(u_k), whose spacing is h σ'(u_k).

With joint velocity limits the optimal profile of a rest-to-rest path typically reaches its
velocity cap within a short boundary layer at each end (the acceleration phase, far shorter
than the path: its length in s is ~ v² / (2 a) against the joint excursion), and a grid coarser
than the layer loses time of the order of its first interval: measured on ur3 with velocity
and acceleration limits, casadi-highs T(N) − T* halved with each doubling of N up to N = 1600
(first order) and fell faster only beyond N = 3200. The map

    σ(u) = u − β sin(2π u) / (2π),   σ'(u) = 1 − β cos(2π u)

is analytic (the transcription's error expansion keeps its smooth form), increasing for
0 <= β < 1, and spaces the grid (1 − β) times finer at both ends and (1 + β) times coarser at
the middle.
"""

from __future__ import annotations

import numpy as np

from toppbench.robots.path import Path
from toppbench.robots.problem import PathProblem


class GradedPath:
    """``path`` at s = σ(u) (see the module docstring); a :class:`toppbench.robots.path.Path` in u.

    Parameters
    ----------
    path
        The original path q(s).
    grading
        β in [0, 1): the grid spacing at the ends is (1 − β) times the uniform one.

    Raises
    ------
    ValueError
        ``grading`` outside [0, 1).
    """

    def __init__(self, path: Path, grading: float) -> None:
        if not 0.0 <= grading < 1.0:
            raise ValueError(f"grading must be in [0, 1), got {grading!r}")
        self.path = path
        self.grading = float(grading)
        self.dof = path.dof

    def position(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """σ(u), σ'(u), σ''(u), each of shape (N,); σ clipped to [0, 1] against round-off."""
        u = np.atleast_1d(np.asarray(u, dtype=float))
        beta, angle = self.grading, 2.0 * np.pi * u
        s = np.clip(u - beta * np.sin(angle) / (2.0 * np.pi), 0.0, 1.0)
        return s, 1.0 - beta * np.cos(angle), 2.0 * np.pi * beta * np.sin(angle)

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


def graded_problem(problem: PathProblem, grading: float) -> PathProblem:
    """The same problem on :class:`GradedPath` (boundary path speeds divided by σ' = 1 − β there)."""
    path = GradedPath(problem.path, grading)
    slope = 1.0 - grading  # σ'(0) = σ'(1)
    return PathProblem(problem.name, problem.robot, path, problem.start_path_speed / slope,
                       problem.end_path_speed / slope)
