"""The path problem: a robot, a path, limits and boundary speeds, and its path-projected dynamics.

Substituting q = q(s) into the dynamics (the paper's eq. 9, with I = s):

    tau(s) = m(s) s̈ + n(s) ṡ² + p(s) ṡ + r(s) + c(s),   for ṡ > 0

    m = M(q) q'                          (inertia, armature included)
    n = M(q) q'' + C(q, q') q'           (centripetal and Coriolis)
    p = K q'                             (viscous friction)
    r = g(q)                             (gravity)
    c = F_c sign(q')                     (Coulomb friction while moving forward along the path)

with q' = dq/ds and q'' = d²q/ds².
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toppbench.robots.path import Path
from toppbench.robots.robot import Robot


def path_torque(coefficients, path_acceleration, path_velocity):
    """Eq. (9): ``m s̈ + n ṡ² + p ṡ + r + c [ṡ > 0]`` from an object with those coefficients.

    Works on :class:`PathDynamics` (arrays (N, n), s̈ and ṡ shaped (N, 1)) and on one point
    (arrays (n,), scalar s̈ and ṡ) alike.
    """
    moving = np.asarray(path_velocity) > 0.0
    return (
        coefficients.inertia * path_acceleration
        + coefficients.quadratic * path_velocity**2
        + coefficients.viscous * path_velocity
        + coefficients.gravity
        + coefficients.coulomb * moving
    )


@dataclass(frozen=True)
class PathDynamics:
    """Path-projected dynamics coefficients sampled at ``s``; every array has shape (N, n)."""

    s: np.ndarray
    inertia: np.ndarray
    """m(s) = M(q) dq/ds."""
    quadratic: np.ndarray
    """n(s) = M(q) d²q/ds² + C(q, dq/ds) dq/ds, the coefficient of ṡ²."""
    viscous: np.ndarray
    """p(s) = K dq/ds, the coefficient of ṡ."""
    gravity: np.ndarray
    """r(s) = g(q(s))."""
    coulomb: np.ndarray
    """c(s) = F_c sign(dq/ds): Coulomb friction while moving forward (ṡ > 0)."""

    def torque(self, path_acceleration: np.ndarray, path_velocity: np.ndarray) -> np.ndarray:
        """Joint torques for s̈ and ṡ given per sample (shape (N,)) or as scalars. Shape (N, n).

        The Coulomb term is included where ṡ > 0 only: at rest it is zero, as in
        :meth:`robots.robot.Robot.inverse_dynamics` without a motion direction.
        """
        sdd = np.asarray(path_acceleration, dtype=float)[..., None] * np.ones((self.s.size, 1))
        sd = np.asarray(path_velocity, dtype=float)[..., None] * np.ones((self.s.size, 1))
        return path_torque(self, sdd, sd)


MAX_PATH_SPEED = 1e6
"""Largest boundary path speed ṡ (1/s; the whole path in a microsecond): beyond any real motion,
and small enough that ṡ² and the torques it drives stay finite floats."""


@dataclass(frozen=True, eq=False)
class PathProblem:
    """Traverse ``path`` from s=0 to s=1 in minimum time within the robot's torque limits.

    Parameters
    ----------
    name
        Problem identifier, used in result rows.
    robot
        The robot with its drives and torque limits.
    path
        The geometric path, with ``path.dof == robot.dof``.
    start_path_speed, end_path_speed
        ṡ at s=0 and at s=1 (0 for rest to rest), at most :data:`MAX_PATH_SPEED`.
    """

    name: str
    robot: Robot
    path: Path
    start_path_speed: float = 0.0
    end_path_speed: float = 0.0

    def __post_init__(self) -> None:
        if self.path.dof != self.robot.dof:
            raise ValueError(f"path has {self.path.dof} joints, robot {self.robot.name} has {self.robot.dof}")
        for label in ("start_path_speed", "end_path_speed"):
            value = getattr(self, label)
            if not np.isfinite(value) or not 0.0 <= value <= MAX_PATH_SPEED:
                raise ValueError(f"{label} must be a number from 0 to {MAX_PATH_SPEED:g}, got {value}")

    @property
    def dof(self) -> int:
        return self.robot.dof

    @property
    def torque_limit(self) -> np.ndarray:
        return self.robot.torque_limit

    def path_dynamics(self, s: np.ndarray) -> PathDynamics:
        """Coefficients of eq. (9) at the samples ``s`` (shape (N,)), each of shape (N, n)."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        q = self.path.q(s)
        tangent = self.path.dq_ds(s)
        curvature = self.path.d2q_ds2(s)
        robot = self.robot
        # One batch: gravity = RNEA(q, 0, 0), then m + r = RNEA(q, 0, q') and n + r = RNEA(q, q', q'').
        zero = np.zeros_like(q)
        torques = robot.rnea_batch(np.concatenate((q, q, q)), np.concatenate((zero, zero, tangent)),
                                   np.concatenate((zero, tangent, curvature)))
        gravity, inertia, quadratic = np.split(torques, 3)
        inertia, quadratic = inertia - gravity, quadratic - gravity
        viscous = robot.viscous_friction * tangent
        coulomb = robot.coulomb_friction * np.sign(tangent)
        return PathDynamics(s, inertia, quadratic, viscous, gravity, coulomb)

    @property
    def constraint_limit(self) -> np.ndarray:
        """Bounds of the rows of :meth:`path_constraints`: torques, then accelerations, then velocities."""
        robot = self.robot
        parts = [robot.torque_limit]
        parts += [robot.acceleration_limit] if robot.acceleration_limit is not None else []
        parts += [robot.velocity_limit] if robot.velocity_limit is not None else []
        return np.concatenate(parts)

    @property
    def constraint_names(self) -> list[str]:
        names = self.robot.joint_names
        out = list(names)
        if self.robot.acceleration_limit is not None:
            out += [f"{name} (acceleration)" for name in names]
        if self.robot.velocity_limit is not None:
            out += [f"{name} (velocity)" for name in names]
        return out

    def path_constraints(self, s: np.ndarray) -> PathDynamics:
        """Every limited quantity as a row of the same form as eq. (9), shape (N, rows) each.

        Torque rows are :meth:`path_dynamics`; a joint acceleration q̈_j = q'_j s̈ + q''_j ṡ² is a
        row with m = q'_j, n = q''_j; a joint velocity q̇_j = q'_j ṡ a row with m = 0 and
        p = q'_j (a "zero-inertia" row that bounds ṡ alone). Bounds: :attr:`constraint_limit`.
        """
        d = self.path_dynamics(s)
        if not self.robot.has_kinematic_limits:
            return d
        tangent, curvature = self.path.dq_ds(d.s), self.path.d2q_ds2(d.s)
        zero = np.zeros_like(tangent)
        rows = [(d.inertia, d.quadratic, d.viscous, d.gravity, d.coulomb)]
        if self.robot.acceleration_limit is not None:
            rows.append((tangent, curvature, zero, zero, zero))
        if self.robot.velocity_limit is not None:
            rows.append((zero, zero, tangent, zero, zero))
        return PathDynamics(d.s, *(np.hstack(parts) for parts in zip(*rows)))
