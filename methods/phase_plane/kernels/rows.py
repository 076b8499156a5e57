"""One point's rows: a row's value, its s̈ at its limit, the s̈ interval, the determining row.

A point is an array (6, R) as :func:`toppbench.methods.phase_plane.kernels.table.point_at` writes it: the
coefficients a, b, c, d, e of every row j of row_j = a_j s̈ + b_j ṡ² + c_j ṡ + d_j + e_j, then
dq/ds; ``limit`` (R,) holds |row_j| <= limit_j.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.settings import ZERO_INERTIA

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart


@numba.njit(cache=True, inline="always")
def inertia_scale(point):
    """max_j |a_j|: the scale :data:`ZERO_INERTIA` is relative to."""
    scale = 0.0
    for j in range(point.shape[1]):
        scale = max(scale, abs(point[0, j]))
    return scale


@numba.njit(cache=True, inline="always")
def bounds_acceleration(inertia, scale):
    """Whether a row of inertia a_j bounds s̈ (|a_j| above :data:`ZERO_INERTIA` × ``scale``, at least
    1e-300). It takes a_j, not the point: an inlined helper binding an array costs reference counts
    in its caller's loop."""
    return abs(inertia) > ZERO_INERTIA * max(scale, 1e-300)


@numba.njit(cache=True)
def row_value(point, j, sdd, b):
    """Row j at (s̈, ṡ² = b). The moving term counts at rest too: a branch at rest is about to
    leave (or has just reached) it along the path, and the one-sided limit there carries the
    friction of that motion (as the verifier's inverse dynamics do)."""
    sd = math.sqrt(max(b, 0.0))
    return point[0, j] * sdd + point[1, j] * b + point[2, j] * sd + point[3, j] + point[4, j]


@numba.njit(cache=True)
def at_bound(point, limit, j, sign, b):
    """s̈ that puts row j at sign × its limit at ṡ² = b."""
    return (sign * limit[j] - row_value(point, j, 0.0, b)) / point[0, j]


@numba.njit(cache=True)
def point_bounds(point, limit, b):
    """The s̈ interval at ṡ² = b: (lower, upper, row of lower, row of upper), the compiled form
    of phase_plane.acceleration_bounds (closed: lower = +inf, upper = -inf). ``point`` (6, R),
    ``limit`` (R,)."""
    rows = limit.size
    scale = inertia_scale(point)
    lower, upper, lower_row, upper_row = -np.inf, np.inf, -1, -1
    for j in range(rows):
        if not bounds_acceleration(point[0, j], scale):
            if abs(row_value(point, j, 0.0, b)) > limit[j] * (1.0 + 1e-12):
                return np.inf, -np.inf, j, j
            continue
        sign = 1.0 if point[0, j] > 0.0 else -1.0
        high = at_bound(point, limit, j, sign, b)
        low = at_bound(point, limit, j, -sign, b)
        if low > lower:
            lower, lower_row = low, j
        if high < upper:
            upper, upper_row = high, j
    return lower, upper, lower_row, upper_row


@numba.njit(cache=True)
def determining_row(point, limit, b, direction, tolerance):
    """The paper's steps 3-4 at (s, ṡ² = b): (row, force sign, s̈), row -1 if the interval is
    closed (beyond ``tolerance``, relative). ``point`` (6, R), ``limit`` (R,)."""
    lower, upper, lower_row, upper_row = point_bounds(point, limit, b)
    closed = (not (np.isfinite(lower) or np.isfinite(upper))) or lower == np.inf or upper == -np.inf
    if closed or lower > upper + tolerance * max(1.0, abs(upper), abs(lower)):
        return -1, 0.0, 0.0
    if direction > 0:
        if upper_row < 0:
            return -1, 0.0, 0.0
        return upper_row, (1.0 if point[0, upper_row] > 0.0 else -1.0), upper
    if lower_row < 0:
        return -1, 0.0, 0.0
    return lower_row, -(1.0 if point[0, lower_row] > 0.0 else -1.0), lower


@numba.njit(cache=True)
def holds_except(point, limit, sdd, b, row):
    """Whether every row but ``row`` holds its limit at (s̈, ṡ² = b), to round-off (1e-9 relative)."""
    for j in range(limit.size):
        if j != row and abs(row_value(point, j, sdd, b)) > limit[j] * (1.0 + 1e-9):
            return False
    return True
