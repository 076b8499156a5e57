"""The path table's evaluation: a point, one row, one column, many points; the table build's transform.

A table (:class:`~toppbench.methods.phase_plane.kernels.settings.PathTableArrays`) holds a Chebyshev series
per piece of s; every value is summed in the order k = 0, 1, ..., degree, so that each way of
evaluating a value (a whole point, one row, one column, three rows at once) gives it bitwise.
The kernels called from Python (``table_*``, :func:`column_sign_bisection`) take the table's
arrays unpacked (some are called one float at a time, where unboxing a tuple argument would cost
more than the kernel); the others take the tuple.
"""

from __future__ import annotations

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.settings import PathTableArrays

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart


@numba.njit(cache=True, inline="always")
def piece_of(breaks, s):
    """The piece of s (N + 1 breaks): the last break <= s, clipped to the pieces 0 .. N - 1."""
    p = np.searchsorted(breaks, s, side="right") - 1
    return min(max(p, 0), breaks.size - 2)


@numba.njit(cache=True, inline="always")
def piece_from(breaks, p, s):
    """:func:`piece_of` searched forward from piece p: for increasing s, a walk instead of a
    search per point."""
    while p < breaks.size - 2 and breaks[p + 1] <= s:
        p += 1
    return p


@numba.njit(cache=True, inline="always")
def local_coordinate(mid, half, p, s):
    """s in piece p's Chebyshev coordinate, clipped to [-1, 1]."""
    return min(max((s - mid[p]) / half[p], -1.0), 1.0)


@numba.njit(cache=True, inline="always")
def coulomb_sign(value):
    """sign(value) as a float: 1, -1, or 0 (also for NaN)."""
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


@numba.njit(cache=True, inline="always")  # inlined into its callers' loops (one source, no call)
def point_on_piece(table, p, s, friction, out):
    """The rows at s on piece p (:func:`piece_of`) into ``out`` (6, R): a, b, c, d, e, then dq/ds.

    Without Coulomb friction (``friction`` False) dq/ds is not summed and e is left as ``out``
    holds it (zero): e = ±0 adds nothing to a row's value but the sign of a zero, which |row|
    drops. The columns a, b, c, d (4 R) and dq/ds (dof) are summed in one flat pass over the
    piece's coefficients (degree outer, column inner, in memory order, which the compiler
    vectorizes); dq/ds is summed in the place of block 4 and moved to block 5 after.
    """
    rows, dof = table.rows, table.dof
    x = local_coordinate(table.mid, table.half, p, s)
    degree = table.coef.shape[1] - 1
    flat = out.reshape(6 * rows)
    series = table.coef[p]
    columns = 4 * rows + dof if friction else 4 * rows
    if degree >= 1:
        for m in range(columns):
            flat[m] = series[0, m] + x * series[1, m]
    else:
        for m in range(columns):
            flat[m] = series[0, m]
    t_prev, t_cur = 1.0, x
    for k in range(2, degree + 1):
        t_prev, t_cur = t_cur, 2.0 * x * t_cur - t_prev
        term = series[k]
        for m in range(columns):
            flat[m] += t_cur * term[m]
    if friction:
        tangent = 4 * rows
        for j in range(dof):
            out[5, j] = flat[tangent + j]
        for j in range(rows):
            out[4, j] = 0.0
        for j in range(dof):
            out[4, j] = table.moving_coefficient[j] * coulomb_sign(out[5, j])


@numba.njit(cache=True)
def point_at(table, s, out):
    """Every row at s into ``out`` (6, R), C-contiguous: a, b, c, d, e (see RowCoefficients), then dq/ds."""
    point_on_piece(table, piece_of(table.breaks, s), s, True, out)


@numba.njit(cache=True)
def table_point(breaks, mid, half, coef, moving_coefficient, rows, dof, s, out):
    """:func:`point_at` with the table's arrays unpacked."""
    point_at(PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof), s, out)


@numba.njit(cache=True, inline="always")
def column_at(table, s, column):
    """One column of the table at s, bitwise as :func:`point_at` sums it (a float)."""
    return table_column(table.breaks, table.mid, table.half, table.coef, s, column)


@numba.njit(cache=True)
def table_column(breaks, mid, half, coef, s, column):
    """:func:`column_at` with the table's arrays unpacked (breaks, mid, half, coef only)."""
    p = piece_of(breaks, s)
    x = local_coordinate(mid, half, p, s)
    degree = coef.shape[1] - 1
    value = coef[p, 0, column] + x * coef[p, 1, column] if degree >= 1 else coef[p, 0, column]
    t_prev, t_cur = 1.0, x
    for k in range(2, degree + 1):
        t_prev, t_cur = t_cur, 2.0 * x * t_cur - t_prev
        value += t_cur * coef[p, k, column]
    return value


@numba.njit(cache=True, inline="always")
def moving_sign(table, s, j):
    """sign(dq_j/ds) at s from the table (the tangent column of joint j only)."""
    return coulomb_sign(column_at(table, s, 4 * table.rows + j))


@numba.njit(cache=True)
def row_at(table, s, row, out):
    """Like :func:`point_at`, for the one row ``row`` only (out[:, row])."""
    rows, dof, coef = table.rows, table.dof, table.coef
    p = piece_of(table.breaks, s)
    x = local_coordinate(table.mid, table.half, p, s)
    degree = coef.shape[1] - 1
    # T_k(x) once for all of the row's columns, each summed in local sums, not through ``out``.
    a, b, c, d = coef[p, 0, row], coef[p, 0, rows + row], coef[p, 0, 2 * rows + row], coef[p, 0, 3 * rows + row]
    tangent_column = 4 * rows + row if row < dof else 0
    tangent = coef[p, 0, tangent_column]
    if degree >= 1:
        a += x * coef[p, 1, row]
        b += x * coef[p, 1, rows + row]
        c += x * coef[p, 1, 2 * rows + row]
        d += x * coef[p, 1, 3 * rows + row]
        tangent += x * coef[p, 1, tangent_column]
    t_prev, t_cur = 1.0, x
    for k in range(2, degree + 1):
        t_prev, t_cur = t_cur, 2.0 * x * t_cur - t_prev
        a += t_cur * coef[p, k, row]
        b += t_cur * coef[p, k, rows + row]
        c += t_cur * coef[p, k, 2 * rows + row]
        d += t_cur * coef[p, k, 3 * rows + row]
        tangent += t_cur * coef[p, k, tangent_column]
    out[0, row], out[1, row], out[2, row], out[3, row] = a, b, c, d
    out[4, row] = 0.0
    if row < dof:
        out[5, row] = tangent
        out[4, row] = table.moving_coefficient[row] * coulomb_sign(tangent)


@numba.njit(cache=True)
def row_at_three(table, s_first, s_second, s_third, row):
    """Row ``row`` at three values of s, bitwise as :func:`row_at` sums each: (a, b, c, d, e,
    dq/ds) at s_first, then at s_second, then at s_third (dq/ds 0 for a row past the dof).

    The Chebyshev recurrence of one point is a chain of dependent multiply-adds; three chains
    side by side overlap their latencies (a Runge–Kutta step knows its stages' s before their
    slopes). Three are faster than two; more run out of registers."""
    rows, dof, coef, mid, half = table.rows, table.dof, table.coef, table.mid, table.half
    degree = coef.shape[1] - 1
    column = 4 * rows + row if row < dof else 0
    p, q, r = piece_of(table.breaks, s_first), piece_of(table.breaks, s_second), piece_of(table.breaks, s_third)
    x = local_coordinate(mid, half, p, s_first)
    y = local_coordinate(mid, half, q, s_second)
    z = local_coordinate(mid, half, r, s_third)
    a1, b1, c1 = coef[p, 0, row], coef[p, 0, rows + row], coef[p, 0, 2 * rows + row]
    d1, g1 = coef[p, 0, 3 * rows + row], coef[p, 0, column]
    a2, b2, c2 = coef[q, 0, row], coef[q, 0, rows + row], coef[q, 0, 2 * rows + row]
    d2, g2 = coef[q, 0, 3 * rows + row], coef[q, 0, column]
    a3, b3, c3 = coef[r, 0, row], coef[r, 0, rows + row], coef[r, 0, 2 * rows + row]
    d3, g3 = coef[r, 0, 3 * rows + row], coef[r, 0, column]
    tx_prev, tx, ty_prev, ty, tz_prev, tz = 1.0, x, 1.0, y, 1.0, z
    for k in range(1, degree + 1):
        if k >= 2:
            tx_prev, tx = tx, 2.0 * x * tx - tx_prev
            ty_prev, ty = ty, 2.0 * y * ty - ty_prev
            tz_prev, tz = tz, 2.0 * z * tz - tz_prev
        a1 += tx * coef[p, k, row]
        b1 += tx * coef[p, k, rows + row]
        c1 += tx * coef[p, k, 2 * rows + row]
        d1 += tx * coef[p, k, 3 * rows + row]
        g1 += tx * coef[p, k, column]
        a2 += ty * coef[q, k, row]
        b2 += ty * coef[q, k, rows + row]
        c2 += ty * coef[q, k, 2 * rows + row]
        d2 += ty * coef[q, k, 3 * rows + row]
        g2 += ty * coef[q, k, column]
        a3 += tz * coef[r, k, row]
        b3 += tz * coef[r, k, rows + row]
        c3 += tz * coef[r, k, 2 * rows + row]
        d3 += tz * coef[r, k, 3 * rows + row]
        g3 += tz * coef[r, k, column]
    e1, e2, e3 = 0.0, 0.0, 0.0
    if row < dof:
        moving = table.moving_coefficient[row]
        e1, e2, e3 = moving * coulomb_sign(g1), moving * coulomb_sign(g2), moving * coulomb_sign(g3)
    else:
        g1, g2, g3 = 0.0, 0.0, 0.0
    return a1, b1, c1, d1, e1, g1, a2, b2, c2, d2, e2, g2, a3, b3, c3, d3, e3, g3


@numba.njit(cache=True)
def table_points(breaks, mid, half, coef, moving_coefficient, rows, dof, s):
    """:func:`point_at` at every s (N,): shape (N, 6, R)."""
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    out = np.empty((s.size, 6, rows))
    for i in range(s.size):
        point_at(table, s[i], out[i])
    return out


@numba.njit(cache=True)
def table_blocks(breaks, mid, half, coef, moving_coefficient, rows, dof, s):
    """:func:`point_at` at every s (N,), block first: shape (6, N, R), so that each block
    (a, b, c, d, e, dq/ds) is one contiguous (N, R) array without a copy."""
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    out = np.empty((6, s.size, rows))
    point = np.empty((6, rows))
    for i in range(s.size):
        point_at(table, s[i], point)
        for block in range(6):
            for j in range(rows):
                out[block, i, j] = point[block, j]
    return out


@numba.njit(cache=True)
def column_sign_bisection(breaks, mid, half, coef, columns, low, high, positive, iterations):
    """Bisection of [low_i, high_i] (N,) on the sign of table column ``columns[i]``: each
    midpoint where the column has the sign of low_i (> 0 where ``positive[i]``, else < 0)
    replaces low_i, any other (the opposite sign, 0 or NaN) replaces high_i. Returns the final
    (low, high), shape (N,) each."""
    low, high = low.copy(), high.copy()
    for i in range(low.size):
        for _ in range(iterations):
            middle = (low[i] + high[i]) / 2.0
            value = table_column(breaks, mid, half, coef, middle, columns[i])
            if (value > 0.0) if positive[i] else (value < 0.0):
                low[i] = middle
            else:
                high[i] = middle
    return low, high


@numba.njit(cache=True)
def chebyshev_apply(matrix, values):
    """``einsum("kj,pjm->pkm", matrix, values)`` summed as NumPy's einsum sums it (j in order,
    from 0): matrix (K, J), values (P, J, M) → (P, K, M)."""
    pieces, count, columns = values.shape
    out = np.zeros((pieces, matrix.shape[0], columns))
    for p in range(pieces):
        for k in range(matrix.shape[0]):
            for j in range(count):
                weight = matrix[k, j]
                for m in range(columns):
                    out[p, k, m] += weight * values[p, j, m]
    return out
