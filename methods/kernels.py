"""The compiled kernels of the phase-plane engine (numba, ``cache=True``).

Kept in their own module so that importing the methods stays cheap: numba is imported (and the
kernels compiled, or loaded from numba's on-disk cache) only when the compiled engine is first
used, see :func:`toppbench.methods.phase_plane.integrator.warm_up`. Where the package directory is not
writable numba falls back to a user-wide cache directory; ``NUMBA_CACHE_DIR`` overrides both.

The table layout is :class:`toppbench.methods.phase_plane.PathTable`'s: a point is an array
(6, R) with a, b, c, d, e of every row (see :class:`toppbench.methods.phase_plane.RowCoefficients`),
then dq/ds in the first dof entries.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.rows import ZERO_INERTIA

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart


def read_only(values) -> np.ndarray:
    """``values`` as a read-only C-contiguous float array (a view; a copy only where it is not one).

    numba compiles a kernel once per read-only flag and memory order of its arguments: where
    callers mix writable arrays with read-only ones (the table's cached grid blocks), passing every
    argument through this keeps to the one version compiled by the engine's warm-up."""
    out = np.ascontiguousarray(values, dtype=float).view()
    out.setflags(write=False)
    return out


@numba.njit(cache=True)
def table_point(breaks, mid, half, coef, moving_coefficient, rows, dof, s, out):
    """Rows at s into ``out`` (6, rows), C-contiguous: a, b, c, d, e (see RowCoefficients), then dq/ds."""
    p = np.searchsorted(breaks, s, side="right") - 1
    p = min(max(p, 0), mid.size - 1)
    _table_point_rows(breaks, mid, half, coef, moving_coefficient, rows, dof, p, s, True, out)


@numba.njit(cache=True)
def table_row(breaks, mid, half, coef, moving_coefficient, rows, dof, s, row, out):
    """Like :func:`table_point`, for the one row ``row`` only (out[:, row])."""
    pieces = mid.size
    p = np.searchsorted(breaks, s, side="right") - 1
    p = min(max(p, 0), pieces - 1)
    x = min(max((s - mid[p]) / half[p], -1.0), 1.0)
    degree = coef.shape[1] - 1
    # As in table_point: T_k(x) once for all of the row's columns, each summed in the order
    # k = 0, 1, ..., degree (in local sums, not through ``out``).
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
        out[4, row] = moving_coefficient[row] * (1.0 if tangent > 0.0 else (-1.0 if tangent < 0.0 else 0.0))


@numba.njit(cache=True)
def table_column(breaks, mid, half, coef, s, column):
    """One column of the table at s, bitwise as :func:`table_point` sums it."""
    pieces = mid.size
    p = np.searchsorted(breaks, s, side="right") - 1
    p = min(max(p, 0), pieces - 1)
    x = min(max((s - mid[p]) / half[p], -1.0), 1.0)
    degree = coef.shape[1] - 1
    value = coef[p, 0, column] + x * coef[p, 1, column] if degree >= 1 else coef[p, 0, column]
    t_prev, t_cur = 1.0, x
    for k in range(2, degree + 1):
        t_prev, t_cur = t_cur, 2.0 * x * t_cur - t_prev
        value += t_cur * coef[p, k, column]
    return value


@numba.njit(cache=True)
def column_sign_bisection(breaks, mid, half, coef, columns, low, high, positive, iterations):
    """Bisection of [low_i, high_i] (N,) on the sign of table column ``columns[i]``: each
    midpoint where the column has the sign of low_i (> 0 where ``positive[i]``, else < 0)
    replaces low_i, any other (the opposite sign, 0 or NaN) replaces high_i. Returns the final
    (low, high)."""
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
    """(lower, upper, row of lower, row of upper) at ṡ² = b, the compiled form of
    phase_plane.acceleration_bounds (closed: lower = +inf, upper = -inf)."""
    rows = limit.size
    scale = 0.0
    for j in range(rows):
        scale = max(scale, abs(point[0, j]))
    lower, upper, lower_row, upper_row = -np.inf, np.inf, -1, -1
    for j in range(rows):
        if not abs(point[0, j]) > ZERO_INERTIA * max(scale, 1e-300):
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
def hermite(s_knots, b_knots, db_start, db_end, s):
    """b at s on a knot curve (s increasing; cubic Hermite with one-sided slopes)."""
    k = np.searchsorted(s_knots, s, side="right") - 1
    k = min(max(k, 0), s_knots.size - 2)
    h = s_knots[k + 1] - s_knots[k]
    x = (s - s_knots[k]) / h
    h00 = (1.0 + 2.0 * x) * (1.0 - x) ** 2
    h10 = x * (1.0 - x) ** 2
    h01 = x * x * (3.0 - 2.0 * x)
    h11 = x * x * (x - 1.0)
    return h00 * b_knots[k] + h10 * h * db_start[k] + h01 * b_knots[k + 1] + h11 * h * db_end[k]


@numba.njit(cache=True)
def hermite_slope(s_knots, b_knots, db_start, db_end, s):
    """db/ds at s on a knot curve (the interval of s, clipped to the curve's), bitwise
    integration.KnotCurve.slope_at (its NumPy form, kept as the test oracle)."""
    k = np.searchsorted(s_knots, s, side="right") - 1
    k = min(max(k, 0), s_knots.size - 2)
    s0, h = s_knots[k], s_knots[k + 1] - s_knots[k]
    x = (s - s0) / h
    return ((6 * x * x - 6 * x) * b_knots[k] / h + (3 * x * x - 4 * x + 1) * db_start[k]
            + (6 * x - 6 * x * x) * b_knots[k + 1] / h + (3 * x * x - 2 * x) * db_end[k])


@numba.njit(cache=True)
def knot_curve_cut(s_knots, b_knots, db_start, db_end, s_from, s_to):
    """integration.KnotCurve.cut in one pass: the curve on [s_from, s_to] (clipped to it), the
    knots strictly inside kept, the new ends with the interpolant's b and, where they fall
    inside an interval, its slope; each new interval keeps the slopes of the interval its middle
    lies in. Returns (s, b, slope_start, slope_end)."""
    s_from, s_to = max(s_from, s_knots[0]), min(s_to, s_knots[-1])
    first = np.searchsorted(s_knots, s_from, side="right")
    last = np.searchsorted(s_knots, s_to, side="left")
    inside = max(last - first, 0)
    s = np.empty(inside + 2)
    b = np.empty(inside + 2)
    s[0], s[-1] = s_from, s_to
    b[0] = hermite(s_knots, b_knots, db_start, db_end, s_from)
    b[-1] = hermite(s_knots, b_knots, db_start, db_end, s_to)
    for i in range(inside):
        s[i + 1], b[i + 1] = s_knots[first + i], b_knots[first + i]
    start, end = np.empty(inside + 1), np.empty(inside + 1)
    k_first, k_last = 0, 0
    for i in range(inside + 1):
        k = np.searchsorted(s_knots, 0.5 * (s[i] + s[i + 1]), side="right") - 1
        k = min(max(k, 0), s_knots.size - 2)
        start[i], end[i] = db_start[k], db_end[k]
        if i == 0:
            k_first = k
        k_last = k
    # Only the two new ends can fall inside an interval: the interpolant's slope there.
    if s[0] != s_knots[k_first]:
        start[0] = hermite_slope(s_knots, b_knots, db_start, db_end, s[0])
    if s[-1] != s_knots[k_last + 1]:
        end[-1] = hermite_slope(s_knots, b_knots, db_start, db_end, s[-1])
    return s, b, start, end


@numba.njit(cache=True)
def hermite_values(s_knots, b_knots, db_start, db_end, s):
    out = np.empty(s.size)
    for i in range(s.size):
        out[i] = hermite(s_knots, b_knots, db_start, db_end, s[i])
    return out




@numba.njit(cache=True)
def table_points(breaks, mid, half, coef, moving_coefficient, rows, dof, s):
    """:func:`table_point` at every s (N,): shape (N, 6, rows)."""
    out = np.empty((s.size, 6, rows))
    for i in range(s.size):
        table_point(breaks, mid, half, coef, moving_coefficient, rows, dof, s[i], out[i])
    return out


@numba.njit(cache=True)
def table_blocks(breaks, mid, half, coef, moving_coefficient, rows, dof, s):
    """:func:`table_point` at every s (N,), block first: shape (6, N, rows), so that each block
    (a, b, c, d, e, dq/ds) is one contiguous (N, rows) array without a copy."""
    out = np.empty((6, s.size, rows))
    point = np.empty((6, rows))
    for i in range(s.size):
        table_point(breaks, mid, half, coef, moving_coefficient, rows, dof, s[i], point)
        for block in range(6):
            for j in range(rows):
                out[block, i, j] = point[block, j]
    return out


# ----------------------------------------------------------------------------- compiled engine
# Everything below runs in numba over ONE table of path coefficients (a per-piece Chebyshev
# interpolant, see toppbench.methods.phase_plane.PathTable): the point evaluation, the s̈ bounds,
# and the branch integrator with its event location. The branch is integrated in s, with state
# (b, t) = (ṡ², time since the branch's start): db/ds = 2 s̈ and dt/ds = 1/ṡ, by Dormand–Prince
# 5(4) steps with error control; every accepted step is a knot, where s̈ comes exactly from the
# dynamics (a high-order profile needs no other samples).

# Stop kinds of a compiled branch.
END, MEET, MVC, STALL, SEGMENTS, KNOTS, UNDERFLOW = 0, 1, 2, 3, 4, 5, 6
REST_FRACTION = 1e-9
"""b = ṡ² below this fraction of a branch's largest, where its steps underflow while it still slows along
its bound, is coming to rest (:func:`integrate_branch`)."""
# Event kinds recorded at the knots where a segment ends.
EVENT_ROW, EVENT_SIGN, EVENT_COULOMB = 10, 11, 12

_C = np.array([0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0])
_A = np.array([[0.0, 0.0, 0.0, 0.0, 0.0],
               [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0],
               [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0],
               [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0],
               [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0],
               [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0]])
_B = np.array([35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0])
# 5th minus 4th order weights (the error estimate), the 7th weight on the FSAL stage.
_E = np.array([71.0 / 57600.0, 0.0, -71.0 / 16695.0, 71.0 / 1920.0, -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0])
# The step's value at its middle from its own seven stages (a continuous extension): weights that
# satisfy every order condition up to order 4 at θ = 1/2 with the second weight 0 (the conditions
# leave one weight free), the free one making the order-5 conditions' residual least (at most
# 4e-4): exact rationals of the tableau, checked by tests/test_methods/test_kernels_midpoint.py.
MIDPOINT_WEIGHTS = np.array([4065621663.0 / 40671770624.0, 0.0, 654639025.0 / 1668178092.0,
                             -2135356325.0 / 61007655936.0, 2686504239.0 / 40671770624.0,
                             -1357103891.0 / 26690849472.0, 8707619.0 / 317748208.0])


@numba.njit(cache=True)
def _slope(point, limit, row, sign, b, direction):
    """(db/ds, dt/ds) with row ``row`` held at ``sign`` × its limit."""
    sdd = at_bound(point, limit, row, sign, b)
    return 2.0 * sdd, direction / math.sqrt(max(b, 1e-300))


@numba.njit(cache=True)
def table_row_triple(breaks, mid, half, coef, moving_coefficient, rows, dof, s_first, s_second, s_third, row):
    """Row ``row`` at three values of s, bitwise as :func:`table_row` sums each: (a, b, c, d, e,
    dq/ds) at s_first, then at s_second, then at s_third (dq/ds 0 for a row past the dof).

    The Chebyshev recurrence of one point is a chain of dependent multiply-adds; three chains
    side by side overlap their latencies (a Runge–Kutta step knows its stages' s before their
    slopes). Three measured faster than two on ur5-s0-rigid; more run out of registers."""
    pieces = mid.size
    degree = coef.shape[1] - 1
    column = 4 * rows + row if row < dof else 0
    p = min(max(np.searchsorted(breaks, s_first, side="right") - 1, 0), pieces - 1)
    q = min(max(np.searchsorted(breaks, s_second, side="right") - 1, 0), pieces - 1)
    r = min(max(np.searchsorted(breaks, s_third, side="right") - 1, 0), pieces - 1)
    x = min(max((s_first - mid[p]) / half[p], -1.0), 1.0)
    y = min(max((s_second - mid[q]) / half[q], -1.0), 1.0)
    z = min(max((s_third - mid[r]) / half[r], -1.0), 1.0)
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
        moving = moving_coefficient[row]
        e1 = moving * (1.0 if g1 > 0.0 else (-1.0 if g1 < 0.0 else 0.0))
        e2 = moving * (1.0 if g2 > 0.0 else (-1.0 if g2 < 0.0 else 0.0))
        e3 = moving * (1.0 if g3 > 0.0 else (-1.0 if g3 < 0.0 else 0.0))
    else:
        g1, g2, g3 = 0.0, 0.0, 0.0
    return a1, b1, c1, d1, e1, g1, a2, b2, c2, d2, e2, g2, a3, b3, c3, d3, e3, g3


@numba.njit(cache=True)
def _slope_of(a, b, c, d, e, limit, sign, speed_squared, direction):
    """:func:`_slope` from one row's coefficients, bitwise as at_bound and row_value compute it."""
    sd = math.sqrt(max(speed_squared, 0.0))
    sdd = (sign * limit - (a * 0.0 + b * speed_squared + c * sd + d + e)) / a
    return 2.0 * sdd, direction / math.sqrt(max(speed_squared, 1e-300))


@numba.njit(cache=True)
def _rk_step(tab, limit, row, sign, direction, s0, b0, t0, f0b, f0t, h, point, stage_b, stage_t, full_end=True):
    """One Dormand–Prince step of size h from (s0, b0, t0) with first stage (f0b, f0t).

    Returns (b1, t1, error b, error t); stage slopes are left in stage_b/stage_t (7 each), and
    ``point`` holds the table at s0 + h (every row if ``full_end``, else the determining one)."""
    breaks, mid, half, coef, moving, rows, dof, friction = tab
    stage_b[0], stage_t[0] = f0b, f0t
    # The stages need the determining row only (a sixth or less of a full point), and their s
    # are known before their slopes: the rows three at a time (stages 1-3, then 4, 5 and the end).
    a1, b1_, c1, d1, e1, _, a2, b2, c2, d2, e2, _, a3, b3, c3, d3, e3, _ = table_row_triple(
        breaks, mid, half, coef, moving, rows, dof, s0 + _C[1] * h, s0 + _C[2] * h, s0 + _C[3] * h, row)
    a4, b4, c4, d4, e4, _, a5, b5, c5, d5, e5, _, a6, b6, c6, d6, e6, g6 = table_row_triple(
        breaks, mid, half, coef, moving, rows, dof, s0 + _C[4] * h, s0 + _C[5] * h, s0 + h, row)
    lim = limit[row]
    for i in range(1, 6):
        yb, yt = b0, t0
        for j in range(i):
            yb += h * _A[i, j] * stage_b[j]
            yt += h * _A[i, j] * stage_t[j]
        if i == 1:
            stage_b[i], stage_t[i] = _slope_of(a1, b1_, c1, d1, e1, lim, sign, yb, direction)
        elif i == 2:
            stage_b[i], stage_t[i] = _slope_of(a2, b2, c2, d2, e2, lim, sign, yb, direction)
        elif i == 3:
            stage_b[i], stage_t[i] = _slope_of(a3, b3, c3, d3, e3, lim, sign, yb, direction)
        elif i == 4:
            stage_b[i], stage_t[i] = _slope_of(a4, b4, c4, d4, e4, lim, sign, yb, direction)
        else:
            stage_b[i], stage_t[i] = _slope_of(a5, b5, c5, d5, e5, lim, sign, yb, direction)
    b1, t1 = b0, t0
    for j in range(6):
        b1 += h * _B[j] * stage_b[j]
        t1 += h * _B[j] * stage_t[j]
    if full_end:
        # table_point; without Coulomb friction the end's events need no dq/ds (e stays 0 in ``point``).
        p = min(max(np.searchsorted(breaks, s0 + h, side="right") - 1, 0), mid.size - 1)
        _table_point_rows(breaks, mid, half, coef, moving, rows, dof, p, s0 + h, friction, point)
    else:
        point[0, row], point[1, row], point[2, row], point[3, row], point[4, row] = a6, b6, c6, d6, e6
        if row < dof:
            point[5, row] = g6
    stage_b[6], stage_t[6] = _slope(point, limit, row, sign, b1, direction)
    eb, et = 0.0, 0.0
    for j in range(7):
        eb += h * _E[j] * stage_b[j]
        et += h * _E[j] * stage_t[j]
    return b1, t1, eb, et


@numba.njit(cache=True)
def _midpoint(b0, t0, h, stage_b, stage_t):
    """(b, t) at the middle of a step of size h from (b0, t0), from the step's seven stage slopes
    (``MIDPOINT_WEIGHTS``): fourth order, at the cost of a few multiply-adds instead of a half step."""
    b_mid, t_mid = b0, t0
    for j in range(7):
        b_mid += h * MIDPOINT_WEIGHTS[j] * stage_b[j]
        t_mid += h * MIDPOINT_WEIGHTS[j] * stage_t[j]
    return b_mid, t_mid


@numba.njit(cache=True)
def _events(point, limit, s, b, row, sign, direction, coulomb, meet_s, meet_b, meet_ds, meet_de, g):
    """Event functions at (s, b) with ``row`` determining; see _CROSSING for their directions."""
    rows = limit.size
    dof = coulomb.size
    sdd = at_bound(point, limit, row, sign, b)
    scale = 0.0
    for k in range(rows):
        scale = max(scale, abs(point[0, k]))
    for k in range(rows):
        if k == row or 0.0 < abs(point[0, k]) <= ZERO_INERTIA * max(scale, 1e-300):
            # A row whose inertia passes through zero here bounds no s̈: where it crosses its
            # limit is judged next to that zero, not on it (a branch passes a singular point
            # there). Rows that never have inertia (velocity caps) are judged everywhere.
            g[2 * k] = 1.0
            g[2 * k + 1] = 1.0
            continue
        value = row_value(point, k, sdd, b)
        g[2 * k] = limit[k] - value
        g[2 * k + 1] = limit[k] + value
    g[2 * rows] = point[0, row]
    for j in range(dof):
        g[2 * rows + 1 + j] = point[5, j] if coulomb[j] else 1.0
    g[2 * rows + 1 + dof] = b
    if meet_s.size >= 2 and meet_s[0] <= s <= meet_s[-1]:
        g[2 * rows + 2 + dof] = b - hermite(meet_s, meet_b, meet_ds, meet_de, s)
    elif meet_s.size >= 2 and direction > 0 and s > meet_s[-1]:
        # A step may overshoot the far end: compare with the end value so the crossing is seen.
        g[2 * rows + 2 + dof] = b - meet_b[-1]
    elif meet_s.size >= 2 and direction < 0 and s < meet_s[0]:
        g[2 * rows + 2 + dof] = b - meet_b[0]
    else:
        g[2 * rows + 2 + dof] = -1.0


@numba.njit(cache=True)
def _crossing(count, rows, dof):
    out = np.zeros(count, dtype=np.int64)
    for k in range(2 * rows):
        out[k] = -1
    out[2 * rows + 1 + dof] = -1  # coming to rest
    out[2 * rows + 2 + dof] = 1  # meeting the other curve from below
    return out


@numba.njit(cache=True)
def determining_row(point, limit, b, direction, tolerance):
    """The paper's steps 3-4 at (s, ṡ² = b): (row, force sign, s̈), row -1 if the interval is closed."""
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


HANDOVER_TOLERANCE = 1e-6
"""Relative agreement of the s̈ of the row that reaches its limit with the branch's s̈ at the
event, below which the event is a hand-over (it is one to round-off where the branch's s̈ is
exact)."""
@numba.njit(cache=True)
def _profile_error(point, limit, b, b1, b_mid, slope_start, slope_end, h, rtol, profile_tolerance):
    """The profile control of a step of size h from b to b1 (slopes db/ds at its ends) whose half
    step gives b_mid, with the table at its end in ``point``: the rows' error of the cubic Hermite
    on the step's halves relative to ``profile_tolerance`` (<= 1: accepted), see
    :func:`integrate_branch`."""
    weight, speed_term = 0.0, 0.0
    for k in range(limit.size):
        weight = max(weight, abs(point[0, k]) / limit[k])
        speed_term = max(speed_term, abs(point[1, k]) * max(b, b1) / limit[k])
    cubic_mid = 0.5 * (b + b1) + 0.125 * h * (slope_start - slope_end)
    # No finer than the knots' own b can make it: their round-off leaves δ, and their
    # rtol the tolerance where the ṡ² term is far beyond the limits (a start at 1e6 1/s).
    floor = max(profile_tolerance, rtol * speed_term)
    miss = max(abs(b_mid - cubic_mid) - 16.0 * 2.2e-16 * max(abs(b), abs(b1), abs(b_mid)), 0.0)
    return 0.096 * miss / (0.5 * abs(h)) * weight / floor


SINGULAR_REACH = 1e-6
"""How far past a row's limit event the determining row's inertia may vanish for the event to
be that zero's (see :func:`_inertia_zero_ahead`): the reach over which a branch is carried onto
a zero-inertia point by its start slope."""


@numba.njit(cache=True)
def _inertia_zero_ahead(tab, row, s, direction, reach):
    """The zero of row ``row``'s inertia m in [s, s + direction × reach] (clipped to [0, 1]) where
    m changes sign there, by bisection on the table's column of m; NaN if it keeps its sign."""
    breaks, mid, half, coef = tab[0], tab[1], tab[2], tab[3]
    far = min(max(s + direction * reach, 0.0), 1.0)
    m_near = table_column(breaks, mid, half, coef, s, row)
    if m_near == 0.0:
        return s
    if m_near * table_column(breaks, mid, half, coef, far, row) > 0.0:
        return np.nan
    near = s
    for _ in range(200):
        middle = 0.5 * (near + far)
        if middle == near or middle == far:
            break
        if table_column(breaks, mid, half, coef, middle, row) * m_near > 0.0:
            near = middle
        else:
            far = middle
    return far


@numba.njit(cache=True)
def _holds_except(point, limit, sdd, b, row):
    """Whether every row but ``row`` holds its limit at (s̈, ṡ² = b), to round-off (1e-9 relative)."""
    for j in range(limit.size):
        if j != row and abs(row_value(point, j, sdd, b)) > limit[j] * (1.0 + 1e-9):
            return False
    return True


KNOT_CAPACITY = 1024
"""Knots a branch's arrays hold at first (they double as needed, up to ``max_knots``)."""


@numba.njit(cache=True)
def _grown(values, used, capacity):
    """A copy of ``values`` with room for ``capacity`` items, its first ``used`` kept."""
    out = np.empty(capacity, dtype=values.dtype)
    out[:used] = values[:used]
    return out


@numba.njit(cache=True)
def integrate_branch(breaks, mid, half, coef, moving, rows, dof, limit, s0, b0, direction, start_tolerance,
                     coulomb, meet_s, meet_b, meet_ds, meet_de, rtol, atol, max_step, max_knots, max_segments,
                     s_end, profile_tolerance):
    """Integrate one branch from (s0, ṡ² = b0) in ``direction`` until its far end ``s_end`` (the
    path's end, or just before a stop of the path, which no branch crosses) or a stop.

    Steps are accepted when the Dormand–Prince estimate meets ``rtol``/``atol`` AND the profile
    made of the step's knots holds the rows to ``profile_tolerance`` (relative to their limits):
    the cubic Hermite over the whole step H misses the step's own b at its middle (its continuous
    extension, :func:`_midpoint`) by δ, so b⁽⁴⁾ ≈ 384 δ / H⁴,
    and the two cubics on the halves (h = H/2) miss s̈ by at most b⁽⁴⁾ h³/(144 √3) ≈ 0.096 δ / h;
    times max_k |a_k|/limit_k that is the rows' error.

    Returns (stop kind, knots s, b, t (K,), interval slopes db/ds at start and end, row and sign
    (K-1,), events (kind, s, b, row, sign) at segment ends (E, 5))."""
    tab = (breaks, mid, half, coef, moving, rows, dof, np.any(coulomb))
    point = np.zeros((6, rows))  # e (row 4) stays 0 where the steps leave it (no Coulomb friction)
    stage_b, stage_t = np.empty(7), np.empty(7)
    half_b, half_t, scratch = np.empty(7), np.empty(7), np.empty((6, rows))
    # The knots' arrays grow as needed: most branches take a few hundred knots, and arrays of
    # max_knots (50 000) each would be fresh memory maps, costing more than such a branch.
    capacity = min(max_knots, KNOT_CAPACITY)
    ks, kb, kt = np.empty(capacity), np.empty(capacity), np.empty(capacity)
    ds0, ds1 = np.empty(capacity), np.empty(capacity)
    krow, ksign = np.empty(capacity, dtype=np.int64), np.empty(capacity)
    events = np.empty((max_segments + 2, 5))
    n_events = 0
    count = 2 * rows + 3 + dof
    crossing = _crossing(count, rows, dof)
    g0, g1, g2 = np.empty(count), np.empty(count), np.empty(count)
    fired = np.zeros(count, dtype=np.bool_)
    after = np.empty((6, rows))
    table_point(breaks, mid, half, coef, moving, rows, dof, s0, point)
    row, sign, _ = determining_row(point, limit, b0, direction, start_tolerance)
    ks[0], kb[0], kt[0] = s0, b0, 0.0
    n = 1
    if row < 0:
        return MVC, ks[:1], kb[:1], kt[:1], ds0[:0], ds1[:0], krow[:0], ksign[:0], events[:0]
    s, b, t = s0, b0, 0.0
    segment_start = s0
    left = -1  # the row the last hand-over left
    segments = 1
    fb, ft = _slope(point, limit, row, sign, b, direction)
    _events(point, limit, s, b, row, sign, direction, coulomb, meet_s, meet_b, meet_ds, meet_de, g0)
    h = direction * min(max_step, 1e-3)
    if b <= 0.0:
        # Leaving rest: ṡ = sqrt(2 s̈ Δs) to first order; one tiny step carries the time analytically.
        h = direction * 1e-10
    status = END
    while True:
        last = direction * (s + h - s_end) >= 0.0
        if last:
            h = s_end - s
        else:
            # Never across a breakpoint of the table (the path's waypoints: the third derivative
            # of q jumps there, and a Hermite interval across it would hold a kink of ds̈/ds).
            k = np.searchsorted(breaks, s, side="right") if direction > 0 else np.searchsorted(breaks, s) - 1
            if 0 < k < breaks.size - 1 and direction * (s + h - breaks[k]) > 0.0:
                h = breaks[k] - s
            # The step the knot really takes: s + h rounds, and next to s = 1 a 1e-10 step would
            # be 1e-6 off, and so would the knot's slope (b1 - b0)/(s1 - s0).
            h = (s + h) - s
        if abs(h) < 1e-15:
            if abs(s - s_end) <= 1e-15:
                status = END
                break
            status = UNDERFLOW
            # Coming to rest: t' = 1/ṡ grows without bound, so the steps shrink to nothing before
            # one carries b below 0 (where the coming-to-rest event would fire). b a vanishing
            # fraction of the branch's largest, still falling along the bound, is that stop.
            table_point(breaks, mid, half, coef, moving, rows, dof, s, scratch)
            if b <= REST_FRACTION * np.max(kb[:n]) and direction * at_bound(scratch, limit, row, sign, b) < 0.0:
                status = STALL
            break
        b1, t1, eb, et = _rk_step(tab, limit, row, sign, direction, s, b, t, fb, ft, h, point, stage_b, stage_t)
        if b <= 0.0:
            t1 = t + 2.0 * abs(h) / math.sqrt(max(b1, 1e-300))
            et = 0.0
        err = max(abs(eb) / (atol + rtol * max(abs(b), abs(b1))), abs(et) / (atol + rtol * max(abs(t), abs(t1))))
        if not err <= 1.0:
            h *= max(0.2, 0.9 * err ** -0.2) if np.isfinite(err) else 0.2
            continue
        s1 = s_end if last else s + h
        # Events inside the accepted step (the point buffer holds the dynamics at s1).
        _events(point, limit, s1, b1, row, sign, direction, coulomb, meet_s, meet_b, meet_ds, meet_de, g1)
        first, first_sigma = -1, 2.0
        for i in range(count):
            up = g0[i] <= 0.0 and g1[i] >= 0.0 and not (g0[i] == 0.0 and g1[i] == 0.0)
            down = g0[i] >= 0.0 and g1[i] <= 0.0 and not (g0[i] == 0.0 and g1[i] == 0.0)
            fired[i] = (up and crossing[i] > 0) or (down and crossing[i] < 0) or ((up or down) and crossing[i] == 0)
        err_profile, half_tried = 0.0, np.nan
        if not np.any(fired):
            # The profile's control, on a step without events (an event cuts the step, and across
            # a Coulomb kink s̈ jumps: no cubic would fit). The middle's b and t come from the step's
            # own stages (fourth order: its error ~h⁵ is far below the cubic's ~h⁴ that the control
            # measures), and are kept below as the middle knot.
            b_mid, t_mid = _midpoint(b, t, h, stage_b, stage_t)
            err_profile = _profile_error(point, limit, b, b1, b_mid, fb, stage_b[6], h, rtol, profile_tolerance)
            if not err_profile <= 1.0:
                h *= max(0.2, 0.9 * err_profile ** (-1.0 / 3.0)) if np.isfinite(err_profile) else 0.2
                continue
            # The knot is at the representable middle s + h/2 rounded: up to half an ulp of s off
            # the middle, which on a step of 1e-10 (leaving rest) is 1e-6 of the step. Carried
            # there along the slope (the exact s̈ there: the row at its bound), the knot's b keeps
            # to its slopes; its s̈ is then that of the corrected b.
            half_tried = (s + 0.5 * (s1 - s)) - s
            table_row(breaks, mid, half, coef, moving, rows, dof, s + half_tried, row, scratch)
            offset = half_tried - 0.5 * h
            if offset != 0.0:
                b_mid += offset * 2.0 * at_bound(scratch, limit, row, sign, b_mid)
                t_mid += offset * direction / math.sqrt(max(b_mid, 1e-300))
            half_b[6] = 2.0 * at_bound(scratch, limit, row, sign, b_mid)
        for i in range(count):
            if not fired[i]:
                continue
            # Illinois regula falsi on σ ∈ [0, 1], each value from a fresh step of size σh.
            lo, hi, g_lo, g_hi = 0.0, 1.0, g0[i], g1[i]
            if g_lo == 0.0 and g_hi != 0.0 and i < 2 * rows:
                # A row at its limit where the step starts (the row a hand-over just left) and
                # past it at the step's end: it may have gone inside first and crossed later
                # (the rows' bounds cross twice within the step). A value inside, nearer the
                # start, brackets that later crossing; none down to 2⁻⁴⁰ of the step: it
                # crossed at once.
                for k in range(1, 41):
                    sigma = 0.5**k
                    bs, ts, _, _ = _rk_step(tab, limit, row, sign, direction, s, b, t, fb, ft, sigma * h, point,
                                            stage_b, stage_t)
                    _events(point, limit, s + sigma * h, bs, row, sign, direction, coulomb, meet_s, meet_b, meet_ds,
                            meet_de, g2)
                    if g2[i] != 0.0 and (g2[i] > 0.0) != (g_hi > 0.0):
                        lo, g_lo = sigma, g2[i]
                        break
                    if g2[i] != 0.0:
                        hi, g_hi = sigma, g2[i]
            sigma = 0.0 if g_lo == 0.0 else hi
            if g_lo != 0.0 and g_hi != 0.0:
                side = 0
                # Bisection after 100 Illinois steps: where g is flat on one side of the root and
                # steep on the other (a branch 2e-10 under a braking arc it runs along, up to the
                # steep curve before it) they creep along the flat side, and the event would be
                # taken where g has not crossed yet.
                for iteration in range(300):
                    sigma = (lo * g_hi - hi * g_lo) / (g_hi - g_lo) if iteration < 100 else 0.5 * (lo + hi)
                    if not (lo < sigma < hi):
                        sigma = 0.5 * (lo + hi)
                    bs, ts, _, _ = _rk_step(tab, limit, row, sign, direction, s, b, t, fb, ft, sigma * h, point,
                                            stage_b, stage_t)
                    _events(point, limit, s + sigma * h, bs, row, sign, direction, coulomb, meet_s, meet_b, meet_ds,
                            meet_de, g2)
                    value = g2[i]
                    if value == 0.0:
                        break
                    if (value > 0.0) == (g_lo > 0.0):
                        lo, g_lo = sigma, value
                        if side == -1:
                            g_hi *= 0.5
                        side = -1
                    else:
                        hi, g_hi = sigma, value
                        if side == 1:
                            g_lo *= 0.5
                        side = 1
                    if (hi - lo) * abs(h) <= 4e-16 * max(1.0, abs(s)) or iteration == 299:
                        sigma = hi
                        break
            if sigma < first_sigma:
                first, first_sigma = i, sigma
        singular_end = False
        if first >= 0:
            h_event = (s + first_sigma * h) - s
            if first == 2 * rows and 0.0 < first_sigma and abs(h_event) <= 1e-6:
                # The determining row's inertia vanishes at the event: its s̈ there is 0/0 (a
                # branch through a zero-inertia singular point), so the step's last stages are
                # noise. Over a step this short the slope at its start carries b and t.
                b1, t1, s1 = b + h_event * fb, t + h_event * ft, s + h_event
                table_point(breaks, mid, half, coef, moving, rows, dof, s1, point)
                singular_end = True
            elif first_sigma > 0.0:
                b1, t1, _, _ = _rk_step(tab, limit, row, sign, direction, s, b, t, fb, ft, h_event, point, stage_b,
                                        stage_t)
                if first < 2 * rows and point[0, first // 2] != 0.0 and point[0, row] != 0.0:
                    # Another row "reaching its limit" just before a zero of the determining row's
                    # inertia is judged with that row's s̈, 0/0 noise there (δs̈ ~ δb n/m): where
                    # the row would take over with another s̈ than the branch has, it is no
                    # hand-over. The branch goes on to the zero, a singular point, as one.
                    k_row, k_sign = first // 2, (1.0 if first % 2 == 0 else -1.0)
                    now = at_bound(point, limit, row, sign, b1)
                    taking_over = at_bound(point, limit, k_row, k_sign, b1)
                    if not abs(taking_over - now) <= HANDOVER_TOLERANCE * max(1.0, abs(now), abs(taking_over)):
                        s_zero = _inertia_zero_ahead(tab, row, s + h_event, direction, SINGULAR_REACH)
                        if not math.isnan(s_zero) and 0.0 < direction * (s_zero - s) <= SINGULAR_REACH:
                            first, h_event = 2 * rows, s_zero - s
                            b1, t1, s1 = b + h_event * fb, t + h_event * ft, s + h_event
                            table_point(breaks, mid, half, coef, moving, rows, dof, s1, point)
                            singular_end = True
                if not singular_end and h_event != 0.0 and (first < 2 * rows or first == 2 * rows + 2 + dof):
                    # The step up to a row's limit or a meet is an interval of the profile too: the
                    # same control (at a Coulomb kink s̈ jumps, at a zero of the row's inertia it is
                    # 0/0, and coming to rest ends the branch).
                    b_mid, _, _, _ = _rk_step(tab, limit, row, sign, direction, s, b, t, fb, ft, 0.5 * h_event, scratch,
                                              half_b, half_t, False)
                    err_event = _profile_error(point, limit, b, b1, b_mid, fb, stage_b[6], h_event, rtol,
                                               profile_tolerance)
                    if not err_event <= 1.0:
                        h = h_event * (max(0.2, 0.9 * err_event ** (-1.0 / 3.0)) if np.isfinite(err_event) else 0.2)
                        continue
                if b <= 0.0:
                    t1 = t + 2.0 * abs(h_event) / math.sqrt(max(b1, 1e-300))
                if not singular_end:
                    s1 = s + h_event
            else:
                b1, t1, s1 = b, t, s
                table_point(breaks, mid, half, coef, moving, rows, dof, s, point)
        if s1 != s:
            if n + 1 >= max_knots:
                status = KNOTS
                break
            if n + 1 >= capacity:
                capacity = min(2 * capacity, max_knots)
                ks, kb, kt = _grown(ks, n, capacity), _grown(kb, n, capacity), _grown(kt, n, capacity)
                ds0, ds1 = _grown(ds0, n, capacity), _grown(ds1, n, capacity)
                krow, ksign = _grown(krow, n, capacity), _grown(ksign, n, capacity)
            kink = 2 * rows < first <= 2 * rows + dof
            if kink:
                # At a Coulomb kink the interval ends with the friction sign from before it.
                table_point(breaks, mid, half, coef, moving, rows, dof, s1 - direction * 1e-12, scratch)
                end_slope = 2.0 * at_bound(scratch, limit, row, sign, b1)
            else:
                scale = 0.0
                for j in range(rows):
                    scale = max(scale, abs(point[0, j]))
                # Next to a zero of the row's inertia its own s̈ is 0/0 (round-off over ~0).
                singular_end = singular_end or abs(point[0, row]) <= ZERO_INERTIA * scale
            if singular_end:
                # The quadratic through the step's ends with its start slope fb.
                end_slope = 2.0 * (b1 - b) / (s1 - s) - fb
            elif not kink:
                end_slope = 2.0 * at_bound(point, limit, row, sign, b1)
            # A knot in the middle of every step too, with the exact s̈ there: the cubic Hermite
            # profile's s̈ error falls like the knot spacing cubed, so this cuts it eightfold for
            # one more row evaluation per step (the profile control's middle, above). A step cut
            # short by an event gets a half step of its own (its stages are the full step's).
            half_h = (s + 0.5 * (s1 - s)) - s
            if first >= 0 or half_h != half_tried:
                b_mid, t_mid, _, _ = _rk_step(tab, limit, row, sign, direction, s, b, t, fb, ft, half_h, scratch,
                                              half_b, half_t, False)
            if b <= 0.0:
                t_mid = t + 2.0 * abs(half_h) / math.sqrt(max(b_mid, 1e-300))
            # A short step carried onto a zero of the row's inertia (at most SINGULAR_REACH): its
            # half step's s̈ is the same 0/0 noise as the end's; the quadratic above, no middle knot.
            carried = singular_end and abs(s1 - s) <= SINGULAR_REACH
            if not carried and direction * half_h > 0.0 and direction * (s1 - (s + half_h)) > 0.0:
                ds0[n - 1], krow[n - 1], ksign[n - 1], ds1[n - 1] = fb, row, sign, half_b[6]
                ks[n], kb[n], kt[n] = s + half_h, b_mid, t_mid
                n += 1
                ds0[n - 1], krow[n - 1], ksign[n - 1], ds1[n - 1] = half_b[6], row, sign, end_slope
            else:  # a step of an ulp or two (up to an event): no double between its ends
                ds0[n - 1], krow[n - 1], ksign[n - 1], ds1[n - 1] = fb, row, sign, end_slope
            ks[n], kb[n], kt[n] = s1, b1, t1
            n += 1
        s, b, t = s1, b1, t1
        if first < 0:
            if s == s_end:
                status = END
                break
            fb, ft = stage_b[6], stage_t[6]
            for i in range(count):
                g0[i] = g1[i]
            grow = min(5.0, max(0.2, 0.9 * err ** -0.2)) if err > 0.0 else 5.0
            if err_profile > 0.0:
                grow = min(grow, max(0.2, 0.9 * err_profile ** (-1.0 / 3.0)))
            h *= grow
            h = direction * min(abs(h), max_step)
            continue
        # An event ends the segment at (s, b).
        if first < 2 * rows:
            k, bound = first // 2, (1.0 if first % 2 == 0 else -1.0)
            scale = 0.0
            for j in range(rows):
                scale = max(scale, abs(point[0, j]))
            m = point[0, k]
            zero_length = abs(s - segment_start) <= 1e-12
            if n >= 2 and ks[n - 1] == s and abs(m) > ZERO_INERTIA * scale and (
                    abs(m) / limit[k] > abs(point[0, row]) / limit[row]):
                # At the event both rows are at their limits with one s̈; an error δb of the
                # event's b moves each row's own s̈ by n δb / m, so the row with the larger inertia
                # (per limit) gives the interval's end s̈ (next to a zero of the determining row's
                # inertia, e.g. where the branch meets the MVC at a singular point, its own is noise).
                # Where that noise set off the event itself, row k's s̈ breaks another row: the
                # interval's start s̈ (a step of this size barely changes it) stands in, if it holds.
                for candidate in (at_bound(point, limit, k, bound, b), 0.5 * ds0[n - 2]):
                    if _holds_except(point, limit, candidate, b, row):
                        ds1[n - 2] = 2.0 * candidate
                        break
            if zero_length or abs(m) <= ZERO_INERTIA * scale or bound * m * direction < 0.0:
                status = MVC
                break
            left = row
            row, sign = k, bound
            kind = EVENT_ROW
        elif first == 2 * rows:
            # Past a zero of the row's inertia the row that bounds s̈ may be another one (at a
            # singular point the row is at its limit with s̈ finite, and the opposite limit
            # would need s̈ without bound): ask the table just past it.
            s_after = min(max(s + direction * 1e-12, 0.0), 1.0)
            table_point(breaks, mid, half, coef, moving, rows, dof, s_after, after)
            row_after, sign_after, _ = determining_row(after, limit, b, direction, 0.0)
            if row_after < 0:
                status = MVC
                break
            if row_after == row:
                sign = -sign
            else:
                row, sign = row_after, sign_after
            kind = EVENT_SIGN
        elif first <= 2 * rows + dof:
            s_after = min(max(s + direction * 1e-12, 0.0), 1.0)
            table_point(breaks, mid, half, coef, moving, rows, dof, s_after, point)
            row, sign, _ = determining_row(point, limit, b, direction, 0.0)
            if row < 0:
                status = MVC
                break
            kind = EVENT_COULOMB
        elif first == 2 * rows + 1 + dof:
            status = STALL
            break
        else:
            status = MEET
            break
        if segments >= max_segments:
            status = SEGMENTS
            break
        events[n_events, 0], events[n_events, 1], events[n_events, 2] = kind, s, b
        events[n_events, 3], events[n_events, 4] = row, sign
        n_events += 1
        segments += 1
        segment_start = s
        # The next interval starts with the friction sign from after a Coulomb kink.
        table_point(breaks, mid, half, coef, moving, rows, dof,
                    min(max(s + direction * 1e-12, 0.0), 1.0) if kind == EVENT_COULOMB else s, point)
        fb, ft = _slope(point, limit, row, sign, b, direction)
        _events(point, limit, s, b, row, sign, direction, coulomb, meet_s, meet_b, meet_ds, meet_de, g0)
        if kind == EVENT_ROW:
            # The row just left is at its limit here, and round-off may put it a hair past:
            # from there no crossing would ever be seen. It starts the segment at (or inside) it.
            g0[2 * left] = max(g0[2 * left], 0.0)
            g0[2 * left + 1] = max(g0[2 * left + 1], 0.0)
        if first > 2 * rows and first <= 2 * rows + dof:
            # Past a Coulomb kink its dq/ds has its new sign; compare from there.
            table_point(breaks, mid, half, coef, moving, rows, dof, min(max(s + direction * 1e-12, 0.0), 1.0), after)
            g0[first] = after[5, first - 2 * rows - 1]
    return (status, ks[:n].copy(), kb[:n].copy(), kt[:n].copy(), ds0[:n - 1].copy(), ds1[:n - 1].copy(),
            krow[:n - 1].copy(), ksign[:n - 1].copy(), events[:n_events].copy())


STOP_NAMES = {END: "end", MEET: "meet", MVC: "mvc", STALL: "stall", SEGMENTS: "segments", KNOTS: "knots",
              UNDERFLOW: "integration"}
EVENT_NAMES = {EVENT_ROW: "constraint", EVENT_SIGN: "inertia_sign", EVENT_COULOMB: "coulomb"}


@numba.njit(cache=True)
def first_negative_root(constant, linear, quadratic):
    """Smallest ṡ > 0 where constant + linear ṡ + quadratic ṡ² turns negative (inf if never; 0
    where it is negative already): the compiled form of phase_plane's vectorized one."""
    if constant < 0.0:
        return 0.0
    if quadratic == 0.0:
        return -constant / linear if linear < 0.0 else np.inf
    root_d = math.sqrt(max(linear * linear - 4.0 * quadratic * constant, 0.0))
    big = -0.5 * (linear + (root_d if linear >= 0.0 else -root_d))
    best = np.inf
    for root in (big / quadratic, constant / big if big != 0.0 else np.inf):
        if root > 0.0 and np.isfinite(root):
            step = root * (1.0 + 1e-9) + 1e-300
            if constant + linear * step + quadratic * step * step < 0.0:
                best = min(best, root)
    return best


ROOT_MARGIN = 1e-9
"""How far above its rounding error a quadratic must stay positive for :func:`_no_root_below` to
skip it: far above the few ulps that evaluating it costs."""


@numba.njit(cache=True)
def _no_root_below(constant, linear, quadratic, bound):
    """True only where :func:`first_negative_root` of q(ṡ) = constant + linear ṡ + quadratic ṡ²
    cannot be below ``bound`` (finite, > 0): q stays above ROOT_MARGIN × its size on all of
    [0, X], X = bound (1 + 1e-9) + 1e-300, the farthest point its root check looks at for a root
    below ``bound``, so no check there can see q < 0 (nor can a linear q's root be below X).
    Then min(bound, root) is bound without the root: the MVC skips the pair, bitwise the same.
    No square root and no division; False wherever a value is not finite."""
    x = bound * (1.0 + 1e-9) + 1e-300
    size = abs(constant) + abs(linear) * x + abs(quadratic) * (x * x)
    floor = ROOT_MARGIN * size
    if not (constant >= floor and constant + linear * x + quadratic * (x * x) >= floor):
        return False
    if quadratic > 0.0 and linear < 0.0 and -linear < 2.0 * quadratic * x:  # the minimum inside (0, X)
        return 4.0 * constant * quadratic - linear * linear >= 4.0 * quadratic * floor
    return True  # concave, or increasing on [0, X]: the smallest value is at an end


@numba.njit(cache=True)
def mvc_point(point, limit):
    """The MVC at one point of the table (see phase_plane.maximum_velocity_curve)."""
    rows = limit.size
    return _mvc_at(point, limit, np.empty((8, rows)), np.empty(rows, dtype=np.bool_), np.full(2, -1))


@numba.njit(cache=True)
def _smallest_on(constant, linear, quadratic, x):
    """The smallest value of constant + linear ṡ + quadratic ṡ² on [0, x] (x finite, > 0)."""
    value = min(constant, constant + linear * x + quadratic * (x * x))
    if quadratic > 0.0 and linear < 0.0 and -linear < 2.0 * quadratic * x:  # the minimum inside
        value = min(value, constant - linear * linear / (4.0 * quadratic))
    return value


@numba.njit(cache=True)
def _pair_quadratic(point, limit, values, j, k):
    """The quadratic in ṡ of pair (j, k) of :func:`_mvc_at`: upper_j − lower_k of two rows with
    a ≠ 0, or for k = -1 / -2 the bound ±(b ṡ² + c ṡ + d + e) <= limit of a row j with a = 0."""
    if k < 0:
        side = 1.0 if k == -1 else -1.0
        offset = point[3, j] + point[4, j]
        return limit[j] - side * offset, -side * point[2, j], -side * point[1, j]
    return values[0, j] - values[1, k], -values[2, j] + values[2, k], -values[3, j] + values[3, k]


@numba.njit(cache=True)
def _mvc_at(point, limit, values, active, hint):
    """:func:`mvc_point` with scratch arrays ``values`` (8, rows) and ``active`` (rows,), and
    ``hint`` (2,): the pair (j, k) that gave the MVC at the previous point (-1: none), updated to
    this point's. The hint's root, where the pair applies here, only bounds which pairs need
    their root (:func:`_no_root_below`): the pairs are taken in the same order and the result is
    the same min, bitwise, whatever the hint. With that bound X, each row's smallest upper and
    largest lower s̈ bound on [0, X] first rule out, one comparison per pair, the pairs whose
    upper_j − lower_k stays above ROOT_MARGIN × its size there (its rounding included)."""
    rows = limit.size
    scale = 0.0
    for j in range(rows):
        scale = max(scale, abs(point[0, j]))
    # Per row with a ≠ 0: both ends of its s̈ interval at ṡ = 0 and its c/a, b/a, each divided
    # once (not once per pair; -x/a is -(x/a) exactly, so the pairs' values are unchanged).
    for j in range(rows):
        a_j = point[0, j]
        active[j] = abs(a_j) > ZERO_INERTIA * max(scale, 1e-300)
        if active[j]:
            sign_j = 1.0 if a_j > 0.0 else -1.0
            values[0, j] = (sign_j * limit[j] - point[3, j] - point[4, j]) / a_j
            values[1, j] = (-sign_j * limit[j] - point[3, j] - point[4, j]) / a_j
            values[2, j] = point[2, j] / a_j
            values[3, j] = point[1, j] / a_j
    bound = np.inf
    j, k = hint[0], hint[1]
    if 0 <= j < rows and ((k < 0 and not active[j]) or (0 <= k < rows and k != j and active[j] and active[k])):
        bound = first_negative_root(*_pair_quadratic(point, limit, values, j, k))
    by_rows = 0.0 < bound < np.inf
    if by_rows:  # per row on [0, X]: the smallest upper bound, the largest lower one, their sizes
        x = bound * (1.0 + 1e-9) + 1e-300
        for j in range(rows):
            if active[j]:
                c, b = values[2, j], values[3, j]
                values[4, j] = _smallest_on(values[0, j], -c, -b, x)
                values[5, j] = -_smallest_on(-values[1, j], c, b, x)
                spread = abs(c) * x + abs(b) * (x * x)
                values[6, j], values[7, j] = abs(values[0, j]) + spread, abs(values[1, j]) + spread
    best = np.inf
    # The rows with a = 0 first, then the pairs, in the order of the vectorized form.
    for j in range(rows):
        if active[j]:
            continue
        for k in (-1, -2):
            best = _lower_by_pair(point, limit, values, j, k, best, bound, hint)
    for j in range(rows):
        if not active[j]:
            continue
        for k in range(rows):
            if k == j or not active[k]:
                continue
            if by_rows and values[4, j] - values[5, k] > ROOT_MARGIN * (values[6, j] + values[7, k]):
                continue  # no root below the bound, whose pair is among these: the min is not here
            best = _lower_by_pair(point, limit, values, j, k, best, bound, hint)
    return best


@numba.njit(cache=True, inline="always")  # inlined into its callers' loops (one source, no call)
def _lower_by_pair(point, limit, values, j, k, best, bound, hint):
    """``best``, or the pair (j, k)'s first root where it is lower (``hint`` is then (j, k))."""
    constant, linear, quadratic = _pair_quadratic(point, limit, values, j, k)
    cap = min(best, bound)
    # A pair whose quadratic stays clear of zero up to the best root known cannot lower the min.
    if 0.0 < cap < np.inf and _no_root_below(constant, linear, quadratic, cap):
        return best
    root = first_negative_root(constant, linear, quadratic)
    if root < best:
        hint[0], hint[1] = j, k
        return root
    return best


@numba.njit(cache=True)
def mvc_of_blocks(blocks, limit):
    """The MVC at every sample of table blocks (6, N, rows) (see :func:`table_blocks`)."""
    count, rows = blocks.shape[1], blocks.shape[2]
    out = np.empty(count)
    point = np.empty((6, rows))
    values, active, hint = np.empty((8, rows)), np.empty(rows, dtype=np.bool_), np.full(2, -1)
    for i in range(count):
        for block in range(6):
            for j in range(rows):
                point[block, j] = blocks[block, i, j]
        out[i] = _mvc_at(point, limit, values, active, hint)
    return out


@numba.njit(cache=True)
def upper_of_blocks(blocks, limit, path_velocity):
    """The tightest upper s̈ bound of the rows with a ≠ 0 at ṡ = path_velocity (N,) on table
    blocks (6, N, rows), inf where no row has a ≠ 0: phase_plane.active_interval's upper, the
    same arithmetic in the same order (bitwise its values)."""
    count, rows = blocks.shape[1], blocks.shape[2]
    out = np.empty(count)
    for i in range(count):
        sd = path_velocity[i]
        moving = 1.0 if sd > 0.0 else 0.0
        scale = 0.0
        for j in range(rows):
            scale = max(scale, abs(blocks[0, i, j]))
        best = np.inf
        for j in range(rows):
            a = blocks[0, i, j]
            if not abs(a) > ZERO_INERTIA * max(scale, 1e-300):
                continue
            sign = 1.0 if a > 0.0 else -1.0
            offset = blocks[3, i, j] + blocks[4, i, j] * moving
            value = (sign * limit[j] - offset) / a + (-blocks[2, i, j] / a) * sd + (-blocks[1, i, j] / a) * (sd * sd)
            best = min(best, value)
        out[i] = best
    return out


@numba.njit(cache=True)
def _gradient(f, s):
    """``np.gradient(f, s)`` in its arithmetic (second-order central differences inside, the
    uniform form where every spacing of s is the same, one-sided first differences at the ends)."""
    count = f.size
    out = np.empty(count)
    dx = np.empty(count - 1)
    for i in range(count - 1):
        dx[i] = s[i + 1] - s[i]
    uniform = True
    for i in range(count - 1):
        uniform = uniform and dx[i] == dx[0]
    for i in range(1, count - 1):
        if uniform:
            out[i] = (f[i + 1] - f[i - 1]) / (2.0 * dx[0])
        else:
            dx1, dx2 = dx[i - 1], dx[i]
            a = -dx2 / (dx1 * (dx1 + dx2))
            b = (dx2 - dx1) / (dx1 * dx2)
            c = dx1 / (dx2 * (dx1 + dx2))
            out[i] = a * f[i - 1] + b * f[i] + c * f[i + 1]
    out[0] = (f[1] - f[0]) / dx[0]
    out[count - 1] = (f[count - 1] - f[count - 2]) / dx[count - 2]
    return out


@numba.njit(cache=True, error_model="numpy")  # x/0 is ±inf or NaN, as in NumPy
def screened_delta(s, mvc, blocks, limit, safety):
    """The grid part of switching_robust.MvcAnalysis.screened_switch_function in its arithmetic,
    for a grid s (N >= 3) with its MVC and table blocks (6, N, rows): (Δ from the grid's own MVC,
    NaN where the MVC is infinite; the mask of the points whose Δ must be the exact one)."""
    count = s.size
    finite = np.empty(count, dtype=np.bool_)
    safe = np.empty(count)
    for i in range(count):
        finite[i] = np.isfinite(mvc[i])
        safe[i] = mvc[i] if finite[i] else 0.0
    slope = _gradient(safe, s)
    accel = upper_of_blocks(blocks, limit, safe)
    curvature = np.empty(count)
    curvature[0] = curvature[count - 1] = np.inf  # one-sided differences at the ends: exact there
    for i in range(1, count - 1):
        curvature[i] = abs(safe[i + 1] - 2.0 * safe[i] + safe[i - 1]) / (s[i] - s[i - 1])
    coarse = np.empty(count)
    suspect = np.empty(count, dtype=np.bool_)
    sign = np.empty(count)
    for i in range(count):
        coarse[i] = accel[i] / safe[i] - slope[i]
        before, after = curvature[i - 1], curvature[(i + 1) % count]  # np.roll wraps around
        bound = safety * max(curvature[i], max(before, after))
        bound += 1e-6 * (abs(accel[i] / safe[i]) + abs(slope[i]))  # the exact Δ's own round-off
        suspect[i] = not finite[i] or not np.isfinite(coarse[i]) or not abs(coarse[i]) > bound
        value = coarse[i] if np.isfinite(coarse[i]) else 0.0
        sign[i] = 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)
    for i in range(count - 1):
        if sign[i] != sign[i + 1]:
            suspect[i] = suspect[i + 1] = True
    suspect[0] = suspect[count - 1] = True
    delta = np.empty(count)
    exact = np.empty(count, dtype=np.bool_)
    for i in range(count):
        exact[i] = finite[i] and (suspect[i] or suspect[i - 1] or suspect[(i + 1) % count])
        delta[i] = coarse[i] if finite[i] else np.nan
    return delta, exact


@numba.njit(cache=True)
def switch_values(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, s, step, known_mvc):
    """Δ(s) = s̈_mvc/ṡ_mvc − dṡ_mvc/ds at every s (N,), the derivative by central differences of
    half-width ``step`` (clipped to [0, 1]); see switching_robust.MvcAnalysis.switch_function.
    ``known_mvc`` (N,) is the MVC at s where the caller has it already (:func:`mvc_of_blocks`), or
    empty."""
    out = np.empty(s.size)
    point = np.empty((6, rows))
    values, active, hint = np.empty((8, rows)), np.empty(rows, dtype=np.bool_), np.full(2, -1)  # mvc_point's
    for i in range(s.size):
        left, right = min(max(s[i] - step, 0.0), 1.0), min(max(s[i] + step, 0.0), 1.0)
        table_point(breaks, mid, half, coef, moving_coefficient, rows, dof, left, point)
        mvc_left = _mvc_at(point, limit, values, active, hint)
        table_point(breaks, mid, half, coef, moving_coefficient, rows, dof, right, point)
        mvc_right = _mvc_at(point, limit, values, active, hint)
        table_point(breaks, mid, half, coef, moving_coefficient, rows, dof, s[i], point)
        mvc = known_mvc[i] if known_mvc.size == s.size else _mvc_at(point, limit, values, active, hint)
        scale = 0.0
        for j in range(rows):
            scale = max(scale, abs(point[0, j]))
        upper = np.inf
        for j in range(rows):
            if abs(point[0, j]) > ZERO_INERTIA * max(scale, 1e-300):
                upper = min(upper, at_bound(point, limit, j, 1.0 if point[0, j] > 0.0 else -1.0, mvc * mvc))
        out[i] = upper / mvc - (mvc_right - mvc_left) / max(right - left, 1e-300)
    return out


@numba.njit(cache=True)
def _moving_sign(breaks, mid, half, coef, rows, dof, s, j):
    """sign(dq_j/ds) at s from the table (the tangent column of joint j only)."""
    pieces = mid.size
    p = np.searchsorted(breaks, s, side="right") - 1
    p = min(max(p, 0), pieces - 1)
    x = min(max((s - mid[p]) / half[p], -1.0), 1.0)
    m = 4 * rows + j
    degree = coef.shape[1] - 1
    t_prev, t_cur = 1.0, x
    value = coef[p, 0, m] + x * coef[p, 1, m] if degree >= 1 else coef[p, 0, m]
    for k in range(2, degree + 1):
        t_prev, t_cur = t_cur, 2.0 * x * t_cur - t_prev
        value += t_cur * coef[p, k, m]
    return 1.0 if value > 0.0 else (-1.0 if value < 0.0 else 0.0)


MIDPOINT_MIN_LENGTH = 1e-7
"""An interval shorter than this in s (next to a rest point) is judged at its knots only: the
Hermite's own error there is nil (its s̈ error falls like h³), and s̈ recomputed from Δb/h would
read the rounding of s itself (ulp(s)/h > 1e-9)."""


@numba.njit(cache=True)
def _piece_from(breaks, p, s):
    """The piece of s as table_point finds it (the last break <= s, clipped to the pieces),
    searched forward from piece p: for increasing s, a walk instead of a search per point."""
    while p < breaks.size - 2 and breaks[p + 1] <= s:
        p += 1
    return p


@numba.njit(cache=True, inline="always")  # inlined into its callers' loops (one source, no call)
def _table_point_rows(breaks, mid, half, coef, moving_coefficient, rows, dof, p, s, friction, out):
    """:func:`table_point` (which calls it with ``friction`` True) on piece p (:func:`_piece_from`);
    without Coulomb friction (``friction`` False) dq/ds is not summed and e is left as ``out``
    holds it (zero): e = ±0 adds nothing to a row's value but the sign of a zero, which |row| drops."""
    x = min(max((s - mid[p]) / half[p], -1.0), 1.0)
    degree = coef.shape[1] - 1
    # The columns a, b, c, d (4 rows) and dq/ds (dof) are summed in one flat pass over the
    # piece's coefficients (degree outer, column inner, in memory order, which the compiler
    # vectorizes), each column in the order k = 0, 1, ..., degree; dq/ds is summed in the place
    # of block 4 and moved to block 5 after.
    flat = out.reshape(6 * rows)
    series = coef[p]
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
            t = out[5, j]
            out[4, j] = moving_coefficient[j] * (1.0 if t > 0.0 else (-1.0 if t < 0.0 else 0.0))


@numba.njit(cache=True)
def knot_excess(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, s, sd, accel_start, accel_end,
                at_midpoints=False):
    """Largest relative excess of any row over its limit on a smooth profile: at every knot with
    the s̈ of the interval after it and of the one before it (where s̈ jumps, each side is judged
    with its own value), or with ``at_midpoints`` at the middle of every interval instead (b = ṡ²
    and s̈ of the cubic Hermite there): (excess, s of the worst point, row).

    Each side takes its Coulomb sign from inside its interval, so that a knot on a friction kink
    (dq_j/ds = 0 there) is judged by the two one-sided limits. Without Coulomb friction dq/ds is
    not needed (:func:`_table_point_rows`)."""
    point = np.zeros((6, rows))
    friction = False
    for j in range(dof):
        friction = friction or moving_coefficient[j] != 0.0
    worst, where, which = -np.inf, s[0], 0
    p = 0  # the knots and the midpoints increase: their pieces are walked to
    for i in range(0 if at_midpoints else s.size):
        p = _piece_from(breaks, p, s[i])
        _table_point_rows(breaks, mid, half, coef, moving_coefficient, rows, dof, p, s[i], friction, point)
        b = sd[i] * sd[i]
        for side in range(2):
            if (side == 0 and i == s.size - 1) or (side == 1 and i == 0):
                continue
            sdd = accel_start[i] if side == 0 else accel_end[i - 1]
            inside = 0.5 * (s[i] + s[i + 1]) if side == 0 else 0.5 * (s[i - 1] + s[i])
            for j in range(rows):
                value = row_value(point, j, sdd, b)
                if j < dof and moving_coefficient[j] != 0.0:
                    value += (moving_coefficient[j] * _moving_sign(breaks, mid, half, coef, rows, dof, inside, j)
                              - point[4, j])
                excess = abs(value) / limit[j] - 1.0
                if excess > worst:
                    worst, where, which = excess, s[i], j
    for i in range(s.size - 1 if at_midpoints else 0):
        # The interval's middle: b = (b0 + b1)/2 + h (b0' − b1')/8, s̈ = b'/2 with
        # b' = 3 (b1 − b0)/(2h) − (b0' + b1')/4 there (the cubic Hermite at x = 1/2).
        h = s[i + 1] - s[i]
        if h < MIDPOINT_MIN_LENGTH:
            continue
        b0, b1 = sd[i] * sd[i], sd[i + 1] * sd[i + 1]
        m0, m1 = 2.0 * accel_start[i], 2.0 * accel_end[i]
        b = 0.5 * (b0 + b1) + h * (m0 - m1) / 8.0
        sdd = 0.5 * (1.5 * (b1 - b0) / h - 0.25 * (m0 + m1))
        p = _piece_from(breaks, p, s[i] + 0.5 * h)
        _table_point_rows(breaks, mid, half, coef, moving_coefficient, rows, dof, p, s[i] + 0.5 * h, friction, point)
        for j in range(rows):
            excess = abs(row_value(point, j, sdd, b)) / limit[j] - 1.0
            if excess > worst:
                worst, where, which = excess, s[i] + 0.5 * h, j
    return worst, where, which


# ----------------------------------------------------------------------------- the table build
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


# ----------------------------------------------------------------------------- the feasibility presolve
@numba.njit(cache=True)
def crawl_gaps(inertia, quadratic, viscous, gravity, coulomb, limit, speeds):
    """The first value of feasibility._margins for C points (arrays (C, rows)) at one speed each
    (speeds (C,)): how far the s̈ interval is closed, relative, inf where a row is not finite."""
    count, rows = inertia.shape
    out = np.empty(count)
    for i in range(count):
        sd = speeds[i]
        moving = 1.0 if sd > 0.0 else 0.0
        low, high, zero_gap, broken = -np.inf, np.inf, -np.inf, False
        for j in range(rows):
            rest = (inertia[i, j] * 0.0 + quadratic[i, j] * (sd * sd) + viscous[i, j] * sd + gravity[i, j]
                    + coulomb[i, j] * moving)
            if not np.isfinite(rest):
                broken = True
            m = inertia[i, j]
            if m != 0.0:
                a, b = (limit[j] - rest) / m, (-limit[j] - rest) / m
                low, high = max(low, min(a, b)), min(high, max(a, b))
            else:
                zero_gap = max(zero_gap, (abs(rest) - limit[j]) / limit[j])
        gap = -np.inf
        if np.isfinite(low) and np.isfinite(high):
            gap = (low - high) / max(max(abs(low), abs(high)), 1e-300)
        if zero_gap > gap:
            gap = zero_gap
        out[i] = np.inf if broken else gap
    return out


# ----------------------------------------------------------------------------- the Hermite time law
@numba.njit(cache=True)
def hermite_half_times(coefficients, interval_length, alpha, beta, k, v, from_end, nodes, weights):
    """The time of each half interval from its end to v (see solution.HermiteTimeLaw): Gauss
    quadrature in v of h |dx/dv| / sqrt(b(x)), with x = ξ(v) = α v² + β v (capped at 1/2) from
    the start, or 1 − ξ(v) from the end; inf where b <= 0 at a node, 0 where v <= 0. Arrays
    (K,) but ``coefficients`` (intervals, 4), ``nodes`` and ``weights`` (G,) on [0, 1]."""
    out = np.empty(v.size)
    for i in range(v.size):
        if not v[i] > 0.0:
            out[i] = 0.0
            continue
        j = k[i]
        a, b_, h = alpha[j], beta[j], interval_length[j]
        c0, c1, c2, c3 = coefficients[j, 0], coefficients[j, 1], coefficients[j, 2], coefficients[j, 3]
        total = 0.0
        for g in range(nodes.size):
            w = v[i] * nodes[g]
            xi = min(w * (a * w + b_), 0.5)
            rate = 2.0 * a * w + b_
            x = 1.0 - xi if from_end else xi
            b = c0 + x * (c1 + x * (c2 + x * c3))
            total += (h * abs(rate) / math.sqrt(b) if b > 0.0 else np.inf) * weights[g]
        out[i] = v[i] * total
    return out


@numba.njit(cache=True)
def hermite_time_law_setup(s, sd, accel_start, accel_end, nodes, weights):
    """The set-up of solution.HermiteTimeLaw in its arithmetic (see there): (h (K-1,),
    coefficients (K-1, 4), α, β and V per half (2, K-1) each, the time of each half from its end
    (K-1,) twice, the first interval at rest with no s̈ to leave or reach it, or -1). With such
    an interval the arrays are not computed (empty)."""
    count = s.size - 1
    h = np.empty(count)
    coefficients = np.empty((count, 4))
    for k in range(count):
        h[k] = s[k + 1] - s[k]
        b0, b1 = sd[k] * sd[k], sd[k + 1] * sd[k + 1]
        # Slopes of b in the local coordinate x: db/dx = h db/ds = 2 h s̈.
        m0, m1 = 2.0 * h[k] * accel_start[k], 2.0 * h[k] * accel_end[k]
        if (b0 == 0.0 and m0 <= 0.0) or (b1 == 0.0 and m1 >= 0.0):
            empty = np.empty(0)
            return empty, np.empty((0, 4)), np.empty((2, 0)), np.empty((2, 0)), np.empty((2, 0)), empty, empty, k
        coefficients[k, 0], coefficients[k, 1] = b0, m0
        coefficients[k, 2] = 3.0 * (b1 - b0) - 2.0 * m0 - m1
        coefficients[k, 3] = 2.0 * (b0 - b1) + m0 + m1
    alpha, beta, extent = np.zeros((2, count)), np.ones((2, count)), np.full((2, count), 0.5)
    for k in range(count):
        for half in range(2):
            # From the start: b0 and its slope m0; from the end: b1 and -m1.
            b_end = coefficients[k, 0] if half == 0 else sd[k + 1] * sd[k + 1]
            slope = coefficients[k, 1] if half == 0 else -(2.0 * h[k] * accel_end[k])
            if 0.5 * slope > b_end:
                root = math.sqrt(b_end)
                alpha[half, k] = 1.0 / slope
                beta[half, k] = 2.0 * root / slope
                extent[half, k] = 0.5 * slope / (math.sqrt(b_end + 0.5 * slope) + root)
    intervals = np.arange(count)
    left = hermite_half_times(coefficients, h, alpha[0], beta[0], intervals, extent[0], False, nodes, weights)
    right = hermite_half_times(coefficients, h, alpha[1], beta[1], intervals, extent[1], True, nodes, weights)
    return h, coefficients, alpha, beta, extent, left, right, -1
