"""Phase-plane tools shared by the integration methods: point-wise dynamics and s̈ bounds.

In the phase plane (s, ṡ) every joint j gives, through ``tau_j = m_j s̈ + n_j ṡ² + p_j ṡ + r_j
+ c_j`` and ``|tau_j| <= τmax_j``, an interval of admissible path accelerations s̈ (when
m_j ≠ 0) or a condition on ṡ alone (when m_j = 0). Their intersection is [lower, upper]; the
maximum-velocity curve (MVC) is where it closes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.problem import PathProblem

# |m_j| below this fraction of the largest |m_k| counts as zero inertia: such a joint bounds ṡ,
# not s̈ (dividing by it would turn round-off into huge accelerations).
ZERO_INERTIA = 1e-10


@dataclass(frozen=True)
class PointDynamics:
    """Path dynamics at one s; every array has shape (n,)."""

    s: float
    inertia: np.ndarray
    quadratic: np.ndarray
    viscous: np.ndarray
    gravity: np.ndarray
    coulomb: np.ndarray

    def torque(self, path_acceleration: float, path_velocity: float) -> np.ndarray:
        """Joint torques at this s for the given s̈ and ṡ (Coulomb included for ṡ > 0)."""
        moving = 1.0 if path_velocity > 0.0 else 0.0
        return (
            self.inertia * path_acceleration
            + self.quadratic * path_velocity**2
            + self.viscous * path_velocity
            + self.gravity
            + self.coulomb * moving
        )

    def velocity_torque(self, path_velocity: float) -> np.ndarray:
        """Torque without the inertial term: n ṡ² + p ṡ + r (+ c while moving). Shape (n,)."""
        return self.torque(0.0, path_velocity)

    def acceleration_at_bound(self, joint: int, sign: float, torque_limit: np.ndarray, path_velocity: float) -> float:
        """s̈ that puts joint ``joint`` at ``sign * torque_limit[joint]`` at this (s, ṡ)."""
        rest = self.velocity_torque(path_velocity)[joint]
        return float((sign * torque_limit[joint] - rest) / self.inertia[joint])

    def acceleration_bounds(self, torque_limit: np.ndarray, path_velocity: float) -> tuple[float, float, int, int]:
        """Admissible s̈ interval at (s, ṡ): (lower, upper, joint of lower, joint of upper).

        A zero-inertia joint whose velocity torque already exceeds its limit closes the
        interval (lower = +inf, upper = -inf, joint index of that joint).
        """
        rest = self.velocity_torque(path_velocity)
        scale = np.max(np.abs(self.inertia)) if self.inertia.size else 0.0
        active = np.abs(self.inertia) > ZERO_INERTIA * max(scale, 1e-300)
        lower, upper, lower_joint, upper_joint = -np.inf, np.inf, -1, -1
        for j in range(self.inertia.size):
            if not active[j]:
                if abs(rest[j]) > torque_limit[j]:
                    return np.inf, -np.inf, j, j
                continue
            a = (torque_limit[j] - rest[j]) / self.inertia[j]
            b = (-torque_limit[j] - rest[j]) / self.inertia[j]
            low, high = (b, a) if a >= b else (a, b)
            if low > lower:
                lower, lower_joint = low, j
            if high < upper:
                upper, upper_joint = high, j
        return float(lower), float(upper), lower_joint, upper_joint


class PointEvaluator:
    """Evaluates :class:`PointDynamics` at scalar s, caching the last few points.

    Integrators and their event functions ask for the same s many times in a row; the cache
    turns those repeats into dictionary look-ups instead of Pinocchio calls.
    """

    def __init__(self, problem: PathProblem, cache_size: int = 64) -> None:
        self.problem = problem
        self._cache: dict[float, PointDynamics] = {}
        self._cache_size = cache_size
        self.evaluations = 0

    def __call__(self, s: float) -> PointDynamics:
        s = float(s)
        hit = self._cache.get(s)
        if hit is not None:
            return hit
        self.evaluations += 1
        d = self.problem.path_dynamics(np.array([s]))
        point = PointDynamics(s, d.inertia[0], d.quadratic[0], d.viscous[0], d.gravity[0], d.coulomb[0])
        if len(self._cache) >= self._cache_size:
            self._cache.pop(next(iter(self._cache)))
        self._cache[s] = point
        return point
