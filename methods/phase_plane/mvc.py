"""The maximum-velocity curve (MVC) in closed form, and the s̈ on it."""

from __future__ import annotations

import numpy as np

from toppbench.methods.phase_plane.rows import RowCoefficients, active_interval, bound_quadratics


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


def maximum_velocity_curve(dynamics, limit: np.ndarray) -> np.ndarray:
    """The MVC at every sample of ``dynamics``: the largest ṡ with a non-empty s̈ interval.

    For rows j and k with a ≠ 0 the interval stays open while ``upper_j(ṡ) >= lower_k(ṡ)``; both
    are quadratics in ṡ (:func:`bound_quadratics`), so each pair gives a quadratic whose first
    positive root closes the interval. A zero-coefficient row bounds ṡ through
    ``|b ṡ² + c ṡ + d + e| <= limit``. The MVC is the smallest such root (``inf`` where the limits
    never bound ṡ). Assumes, as every TOPP method does, that the admissible ṡ at each s form one
    interval [0, MVC(s)].

    Parameters
    ----------
    dynamics
        :class:`toppbench.robots.problem.PathDynamics` or :class:`RowCoefficients` at N samples.
    limit
        Shape (R,).

    Returns
    -------
    np.ndarray
        Shape (N,).
    """
    rows = dynamics if isinstance(dynamics, RowCoefficients) else RowCoefficients.of(dynamics)
    quadratics = bound_quadratics(rows, limit)
    (up0, slope1, slope2), low0, active = quadratics.upper, quadratics.lower[0], quadratics.active
    limit = np.broadcast_to(limit, rows.acceleration.shape)
    offset = rows.constant + rows.moving
    mvc = np.full(rows.acceleration.shape[0], np.inf)
    count = rows.acceleration.shape[1]
    for j in range(count):
        for k in range(count):
            if j == k:
                continue
            pair = active[:, j] & active[:, k]
            root = _first_negative_root(up0[:, j] - low0[:, k], slope1[:, j] - slope1[:, k],
                                        slope2[:, j] - slope2[:, k])
            mvc = np.where(pair, np.minimum(mvc, root), mvc)
    for k in range(count):
        still = ~active[:, k]
        for side in (1.0, -1.0):
            # side * (b ṡ² + c ṡ + offset) <= limit  <=>  limit - side * (...) >= 0
            root = _first_negative_root(limit[:, k] - side * offset[:, k], -side * rows.speed[:, k],
                                        -side * rows.speed_squared[:, k])
            mvc = np.where(still, np.minimum(mvc, root), mvc)
    return mvc


def mvc_acceleration(rows: RowCoefficients, limit: np.ndarray, mvc: np.ndarray) -> np.ndarray:
    """The admissible s̈ on the MVC: the tightest upper bound of the rows with a ≠ 0 there (= the
    lower one; a zero-coefficient row that defines the MVC is on its bound, not over it). Shape (N,)."""
    return active_interval(rows, limit, mvc)[1]

