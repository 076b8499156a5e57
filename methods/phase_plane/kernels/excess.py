"""The rows' excess over their limits on a smooth profile (the compiled check of an answer's profile).

A smooth profile is knots s (K,) with ṡ there and the s̈ of the interval after and before each
knot (K - 1,) each: b = ṡ² is the cubic Hermite with slopes 2 s̈ between the knots.
"""

from __future__ import annotations

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.rows import row_value
from toppbench.methods.phase_plane.kernels.settings import PathTableArrays
from toppbench.methods.phase_plane.kernels.table import moving_sign, piece_from, point_on_piece

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart

MIDPOINT_MIN_LENGTH = 1e-7
"""An interval shorter than this in s (next to a rest point) is judged at its knots only: the
Hermite's own error there is nil (its s̈ error falls like h³), and s̈ recomputed from Δb/h would
read the rounding of s itself (ulp(s)/h > 1e-9)."""


@numba.njit(cache=True)
def knot_excess(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, s, sd, accel_start, accel_end,
                at_midpoints=False):
    """Largest relative excess of any row over its limit on a smooth profile: at every knot with
    the s̈ of the interval after it and of the one before it (where s̈ jumps, each side is judged
    with its own value), or with ``at_midpoints`` at the middle of every interval instead.

    Each side takes its Coulomb sign from inside its interval, so that a knot on a friction kink
    (dq_j/ds = 0 there) is judged by the two one-sided limits. Without Coulomb friction dq/ds is
    not needed (:func:`~toppbench.methods.phase_plane.kernels.table.point_on_piece`).

    Parameters
    ----------
    breaks, mid, half, coef, moving_coefficient, rows, dof
        The table's arrays unpacked (:class:`~toppbench.methods.phase_plane.kernels.settings.PathTableArrays`).
    limit
        Shape (R,).
    s, sd
        Shape (K,): the knots and ṡ there.
    accel_start, accel_end
        Shape (K - 1,): s̈ at the start and the end of each interval.
    at_midpoints
        Judge the intervals' middles (b and s̈ of the cubic Hermite there) instead of the knots.

    Returns
    -------
    (float, float, int)
        The excess, s of the worst point, its row.
    """
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    point = np.zeros((6, rows))
    friction = False
    for j in range(dof):
        friction = friction or moving_coefficient[j] != 0.0
    worst, where, which = -np.inf, s[0], 0
    p = 0  # the knots and the midpoints increase: their pieces are walked to
    for i in range(0 if at_midpoints else s.size):
        p = piece_from(breaks, p, s[i])
        point_on_piece(table, p, s[i], friction, point)
        b = sd[i] * sd[i]
        for side in range(2):
            if (side == 0 and i == s.size - 1) or (side == 1 and i == 0):
                continue
            sdd = accel_start[i] if side == 0 else accel_end[i - 1]
            inside = 0.5 * (s[i] + s[i + 1]) if side == 0 else 0.5 * (s[i - 1] + s[i])
            for j in range(rows):
                value = row_value(point, j, sdd, b)
                if j < dof and moving_coefficient[j] != 0.0:
                    value += moving_coefficient[j] * moving_sign(table, inside, j) - point[4, j]
                excess = abs(value) / limit[j] - 1.0
                if excess > worst:
                    worst, where, which = excess, s[i], j
    for i in range(s.size - 1 if at_midpoints else 0):
        # The cubic Hermite at x = 1/2: b = (b0 + b1)/2 + h (b0' − b1')/8, s̈ = b'/2 with
        # b' = 3 (b1 − b0)/(2h) − (b0' + b1')/4.
        h = s[i + 1] - s[i]
        if h < MIDPOINT_MIN_LENGTH:
            continue
        b0, b1 = sd[i] * sd[i], sd[i + 1] * sd[i + 1]
        m0, m1 = 2.0 * accel_start[i], 2.0 * accel_end[i]
        b = 0.5 * (b0 + b1) + h * (m0 - m1) / 8.0
        sdd = 0.5 * (1.5 * (b1 - b0) / h - 0.25 * (m0 + m1))
        p = piece_from(breaks, p, s[i] + 0.5 * h)
        point_on_piece(table, p, s[i] + 0.5 * h, friction, point)
        for j in range(rows):
            excess = abs(row_value(point, j, sdd, b)) / limit[j] - 1.0
            if excess > worst:
                worst, where, which = excess, s[i] + 0.5 * h, j
    return worst, where, which
