"""Phase-plane tools shared by the integration methods: point-wise dynamics and s̈ bounds.

In the phase plane (s, ṡ) every joint j gives, through ``tau_j = m_j s̈ + n_j ṡ² + p_j ṡ + r_j
+ c_j`` and ``|tau_j| <= τmax_j``, an interval of admissible path accelerations s̈ (when
m_j ≠ 0) or a condition on ṡ alone (when m_j = 0). Their intersection is [lower, upper]; the
maximum-velocity curve (MVC) is where it closes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from toppbench.robots.problem import PathProblem, path_torque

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
        return path_torque(self, path_acceleration, path_velocity)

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
                # A zero-inertia row bounds ṡ only; round-off on its bound (as on a velocity cap
                # the profile rides) is not a violation.
                if abs(rest[j]) > torque_limit[j] * (1.0 + 1e-12):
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


class ChebyshevDynamics:
    """Path dynamics interpolated on each smooth piece of the path by Chebyshev polynomials.

    Within one piece of a spline path q(s) is a polynomial, so m, n, p, r are analytic in s and
    their Chebyshev interpolants converge exponentially. All Pinocchio calls happen at build time,
    in one batch (``degree + 1`` nodes per piece); evaluating a point is then a few vector
    operations instead of three RNEA calls and three spline evaluations. The build checks the
    interpolant against exact evaluations between the nodes and raises the degree (up to 96)
    until the largest relative error is below ``accuracy``; ``ValueError`` if it never is.
    Coulomb friction keeps its exact sign(dq/ds) form, with dq/ds interpolated too (exact, as a
    cubic is a low-degree polynomial).
    """

    def __init__(self, problem: PathProblem, breakpoints: np.ndarray, degree: int = 24, accuracy: float = 1e-12) -> None:
        self.problem = problem
        self.breakpoints = np.asarray(breakpoints, dtype=float)
        self.n = problem.constraint_limit.size  # rows: torques, then kinematic limits
        self.dof = problem.dof
        self.coulomb_coefficient = problem.robot.coulomb_friction
        pieces = self.breakpoints.size - 1
        while True:
            nodes = np.cos(np.pi * (np.arange(degree + 1) + 0.5) / (degree + 1))
            mid = (self.breakpoints[:-1] + self.breakpoints[1:]) / 2.0
            half = (self.breakpoints[1:] - self.breakpoints[:-1]) / 2.0
            s_nodes = (mid[:, None] + half[:, None] * nodes[None, :]).ravel()
            values = self._exact(s_nodes).reshape(pieces, degree + 1, -1)
            # Interpolation at the nodes: coefficients by the discrete Chebyshev transform.
            basis = np.polynomial.chebyshev.chebvander(nodes, degree)  # (deg+1, deg+1)
            inverse = np.linalg.inv(basis)
            self.coefficients = np.einsum("kj,pjm->pkm", inverse, values)  # (pieces, deg+1, 5n)
            self.mid, self.half, self.degree = mid, half, degree
            self._orders = np.arange(degree + 1, dtype=float)
            probe = (mid[:, None] + half[:, None] * np.linspace(-0.97, 0.97, 7)[None, :]).ravel()
            exact = self._exact(probe)
            approx = np.array([self._values(s) for s in probe])
            # Relative to each block's size (m, n, p, r, dq/ds over all joints): a column that is
            # zero throughout, such as the gravity torque of a vertical axis, must not divide.
            flat = values.reshape(-1, values.shape[-1])
            block = [np.abs(flat[:, k * self.n:(k + 1) * self.n]).max() for k in range(4)]
            block.append(np.abs(flat[:, 4 * self.n:]).max())
            scale = np.concatenate([np.full(self.n, b) for b in block[:4]] + [np.full(self.dof, block[4])])
            scale = np.maximum(scale, 1e-300)
            self.error = float(np.max(np.abs(approx - exact) / scale))
            if self.error <= accuracy:
                break
            if degree >= 96:
                raise ValueError(f"Chebyshev interpolation reached only {self.error:.1e} (degree {degree})")
            degree = min(2 * degree, 96)

    def _exact(self, s: np.ndarray) -> np.ndarray:
        d = self.problem.path_constraints(s)
        tangent = self.problem.path.dq_ds(s)
        return np.hstack((d.inertia, d.quadratic, d.viscous, d.gravity, tangent))

    def _values(self, s: float) -> np.ndarray:
        piece = int(np.clip(np.searchsorted(self.breakpoints, s, side="right") - 1, 0, self.mid.size - 1))
        x = min(max((s - self.mid[piece]) / self.half[piece], -1.0), 1.0)
        # T_k(x) = cos(k arccos x), then one dot product with the piece's coefficients.
        return np.cos(self._orders * math.acos(x)) @ self.coefficients[piece]

    def __call__(self, s: float) -> PointDynamics:
        v = self._values(s)
        n = self.n
        coulomb = np.zeros(n)
        coulomb[: self.dof] = self.coulomb_coefficient * np.sign(v[4 * n:])
        return PointDynamics(s, v[:n], v[n:2 * n], v[2 * n:3 * n], v[3 * n:4 * n], coulomb)


class PointEvaluator:
    """Evaluates :class:`PointDynamics` at scalar s, caching the last few points.

    Integrators and their event functions ask for the same s many times in a row; the cache
    turns those repeats into dictionary look-ups. ``source`` evaluates a point (default: the
    exact path dynamics, three RNEA calls; or a :class:`ChebyshevDynamics`).
    """

    def __init__(self, problem: PathProblem, cache_size: int = 64, source=None) -> None:
        self.problem = problem
        self._cache: dict[float, PointDynamics] = {}
        self._cache_size = cache_size
        self._source = source or self._exact
        self.evaluations = 0

    def _exact(self, s: float) -> PointDynamics:
        d = self.problem.path_constraints(np.array([s]))
        return PointDynamics(s, d.inertia[0], d.quadratic[0], d.viscous[0], d.gravity[0], d.coulomb[0])

    def __call__(self, s: float) -> PointDynamics:
        s = float(s)
        hit = self._cache.get(s)
        if hit is not None:
            return hit
        self.evaluations += 1
        point = self._source(s)
        if len(self._cache) >= self._cache_size:
            self._cache.pop(next(iter(self._cache)))
        self._cache[s] = point
        return point


def _first_negative_root(constant: np.ndarray, linear: np.ndarray, quadratic: np.ndarray) -> np.ndarray:
    """Smallest ṡ > 0 where q(ṡ) = constant + linear ṡ + quadratic ṡ² turns negative (inf if never).

    Where q(0) = constant < 0 already, the answer is 0.
    """
    out = np.full(constant.shape, np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        discriminant = linear**2 - 4.0 * quadratic * constant
        root_d = np.sqrt(np.maximum(discriminant, 0.0))
        # Numerically stable roots of a quadratic.
        sign = np.where(linear >= 0.0, 1.0, -1.0)
        big = -0.5 * (linear + sign * root_d)
        roots_a = np.where(quadratic != 0.0, big / quadratic, np.inf)
        roots_b = np.where(big != 0.0, constant / big, np.inf)
        linear_root = np.where(linear < 0.0, -constant / linear, np.inf)
    candidates = np.stack((roots_a, roots_b))
    candidates = np.where((candidates > 0.0) & np.isfinite(candidates), candidates, np.inf)
    # Keep a root only where q really goes from >= 0 to < 0 there: just past the root q < 0.
    def goes_negative(root):
        step = root * (1.0 + 1e-9) + 1e-300
        with np.errstate(invalid="ignore", over="ignore"):
            return constant + linear * step + quadratic * step**2 < 0.0
    for k in range(2):
        candidates[k] = np.where(goes_negative(candidates[k]), candidates[k], np.inf)
    quadratic_root = np.min(candidates, axis=0)
    is_linear = quadratic == 0.0
    out = np.where(is_linear, np.where(linear < 0.0, linear_root, np.inf), quadratic_root)
    return np.where(constant < 0.0, 0.0, out)


def maximum_velocity_curve(dynamics, torque_limit: np.ndarray) -> np.ndarray:
    """The MVC at every sample of ``dynamics``: the largest ṡ with a non-empty s̈ interval.

    For joints j and k with m ≠ 0 the interval stays open while ``upper_j(ṡ) >= lower_k(ṡ)``;
    both bounds are ``(±τmax − r − c − p ṡ − n ṡ²)/m``, so each pair gives a quadratic in ṡ
    (linear in ṡ² without viscous friction) whose first positive root closes the interval.
    A zero-inertia joint bounds ṡ through ``|n ṡ² + p ṡ + r + c| <= τmax``. The MVC is the
    smallest such root (``inf`` where the limits never bound ṡ). Assumes, as every TOPP
    method does, that the admissible ṡ at each s form one interval [0, MVC(s)].

    Parameters
    ----------
    dynamics
        :class:`toppbench.robots.problem.PathDynamics` at N samples.
    torque_limit
        Shape (n,).

    Returns
    -------
    np.ndarray
        Shape (N,).
    """
    m, n, p = dynamics.inertia, dynamics.quadratic, dynamics.viscous
    offset = dynamics.gravity + dynamics.coulomb
    limit = np.broadcast_to(torque_limit, m.shape)
    scale = np.max(np.abs(m), axis=1, keepdims=True)
    active = np.abs(m) > ZERO_INERTIA * np.maximum(scale, 1e-300)
    safe_m = np.where(active, m, 1.0)
    sign = np.sign(safe_m)
    # Bounds as c0 + c1 ṡ + c2 ṡ² per joint.
    up0 = (sign * limit - offset) / safe_m
    low0 = (-sign * limit - offset) / safe_m
    slope1 = -p / safe_m
    slope2 = -n / safe_m
    mvc = np.full(m.shape[0], np.inf)
    dof = m.shape[1]
    for j in range(dof):
        for k in range(dof):
            if j == k:
                continue
            pair = active[:, j] & active[:, k]
            root = _first_negative_root(up0[:, j] - low0[:, k], slope1[:, j] - slope1[:, k], slope2[:, j] - slope2[:, k])
            mvc = np.where(pair, np.minimum(mvc, root), mvc)
    for k in range(dof):
        still = ~active[:, k]
        for side in (1.0, -1.0):
            # side * (n ṡ² + p ṡ + offset) <= τmax  <=>  τmax - side * (...) >= 0
            root = _first_negative_root(limit[:, k] - side * offset[:, k], -side * p[:, k], -side * n[:, k])
            mvc = np.where(still, np.minimum(mvc, root), mvc)
    return mvc
