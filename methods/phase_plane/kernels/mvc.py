"""The maximum-velocity curve (MVC), the switch function Δ on it, and the presolve's gaps.

The MVC at a point is the least ṡ where the s̈ interval of its rows closes: the first root of
upper_j − lower_k over every pair of rows with a ≠ 0, and of the velocity-only bound of every row
with a = 0 (:func:`mvc_point`). Where rest itself is inadmissible (the admissible speeds have a
floor: centripetal terms help against gravity) it is the top of the lowest band of admissible
speeds above that floor (:func:`admissible_band`). Points are arrays (6, R) (see
:mod:`~toppbench.methods.phase_plane.kernels.rows`), table blocks arrays (6, N, R) (see
:func:`~toppbench.methods.phase_plane.kernels.table.table_blocks`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.rows import at_bound, bounds_acceleration, inertia_scale
from toppbench.methods.phase_plane.kernels.settings import ZERO_INERTIA, PathTableArrays
from toppbench.methods.phase_plane.kernels.table import point_at

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart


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
    """The MVC at one point of the table (see phase_plane.maximum_velocity_curve; where rest is
    inadmissible that NumPy form gives 0, this one the top of the band above the floor)."""
    rows = limit.size
    return mvc_at(point, limit, np.empty((8, rows)), np.empty(rows, dtype=np.bool_), np.full(2, -1))


@numba.njit(cache=True)
def _smallest_on(constant, linear, quadratic, x):
    """The smallest value of constant + linear ṡ + quadratic ṡ² on [0, x] (x finite, > 0)."""
    value = min(constant, constant + linear * x + quadratic * (x * x))
    if quadratic > 0.0 and linear < 0.0 and -linear < 2.0 * quadratic * x:  # the minimum inside
        value = min(value, constant - linear * linear / (4.0 * quadratic))
    return value


@numba.njit(cache=True)
def _pair_quadratic(point, limit, values, j, k):
    """The quadratic in ṡ of pair (j, k) of :func:`mvc_at`: upper_j − lower_k of two rows with
    a ≠ 0, or for k = -1 / -2 the bound ±(b ṡ² + c ṡ + d + e) <= limit of a row j with a = 0."""
    if k < 0:
        side = 1.0 if k == -1 else -1.0
        offset = point[3, j] + point[4, j]
        return limit[j] - side * offset, -side * point[2, j], -side * point[1, j]
    return values[0, j] - values[1, k], -values[2, j] + values[2, k], -values[3, j] + values[3, k]


@numba.njit(cache=True)
def mvc_at(point, limit, values, active, hint):
    """:func:`mvc_point` with scratch arrays ``values`` (8, rows) and ``active`` (rows,), and
    ``hint`` (2,): the pair (j, k) that gave the MVC at the previous point (-1: none), updated to
    this point's. The hint's root, where the pair applies here, only bounds which pairs need
    their root (:func:`_no_root_below`): the pairs are taken in the same order and the result is
    the same min, bitwise, whatever the hint. With that bound X, each row's smallest upper and
    largest lower s̈ bound on [0, X] first rule out, one comparison per pair, the pairs whose
    upper_j − lower_k stays above ROOT_MARGIN × its size there (its rounding included)."""
    rows = limit.size
    scale = inertia_scale(point)
    # Per row with a ≠ 0: both ends of its s̈ interval at ṡ = 0 and its c/a, b/a, each divided
    # once (not once per pair; -x/a is -(x/a) exactly, so the pairs' values are unchanged).
    for j in range(rows):
        a_j = point[0, j]
        active[j] = bounds_acceleration(a_j, scale)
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
    if best == 0.0:  # rest is inadmissible here: the MVC is the top of the band above the floor
        return admissible_band(point, limit, values, active)[1]
    return best


@numba.njit(cache=True)
def _admissible(quadratics, count, speed):
    """Whether every one of the first ``count`` quadratics (C, 3) is >= 0 at ``speed``."""
    for i in range(count):
        if quadratics[i, 0] + quadratics[i, 1] * speed + quadratics[i, 2] * (speed * speed) < 0.0:
            return False
    return True


@numba.njit(cache=True)
def admissible_band(point, limit, values, active):
    """The lowest band [floor, top] of admissible ṡ >= 0 at a point: (floor, top), (NaN, 0) if no
    ṡ is admissible. ``values`` and ``active`` as :func:`mvc_at` leaves them (each row's s̈ bounds).

    Where centripetal terms help against gravity, rest can be inadmissible and faster speeds not
    (the admissible set has a floor): the MVC, the first closure of the s̈ interval going up from
    rest, is 0 there, and the band's top is the MVC that the switching-point search needs. The
    band's ends are roots of the pair quadratics of :func:`mvc_at`; between two consecutive roots
    each quadratic keeps its sign, so one test at the middle tells an admissible stretch.
    """
    rows = limit.size
    quadratics = np.empty((rows * rows + 2 * rows, 3))
    count = 0
    for j in range(rows):
        if active[j]:
            for k in range(rows):
                if k != j and active[k]:
                    quadratics[count] = _pair_quadratic(point, limit, values, j, k)
                    count += 1
        else:
            for k in (-1, -2):
                quadratics[count] = _pair_quadratic(point, limit, values, j, k)
                count += 1
    return lowest_band(quadratics, count)


@numba.njit(cache=True)
def lowest_band(quadratics, count):
    """The lowest band [floor, top] of ṡ >= 0 where each of the first ``count`` quadratics
    (C, 3) (constant, linear, quadratic coefficients) is >= 0: (floor, top), (NaN, 0) if none.

    Between consecutive roots each quadratic keeps its sign, so one test at the middle tells an
    admissible stretch."""
    roots = np.empty(2 * count)
    found = 0
    for i in range(count):
        constant, linear, quadratic = quadratics[i, 0], quadratics[i, 1], quadratics[i, 2]
        if quadratic == 0.0:
            if linear != 0.0:
                roots[found] = -constant / linear
                found += 1
            continue
        discriminant = linear * linear - 4.0 * quadratic * constant
        if not discriminant >= 0.0:
            continue
        big = -0.5 * (linear + math.copysign(math.sqrt(discriminant), linear))
        roots[found] = big / quadratic
        found += 1
        if big != 0.0:
            roots[found] = constant / big
            found += 1
    ends = np.sort(roots[:found])
    floor, top, low = np.nan, 0.0, 0.0
    for i in range(found + 1):
        high = ends[i] if i < found else np.inf
        if not high > low:  # a root at or below the last end, or not finite
            continue
        middle = 0.5 * (low + high) if high < np.inf else 2.0 * low + 1.0
        if _admissible(quadratics, count, middle):
            if math.isnan(floor):
                floor = low
            top = high
        elif not math.isnan(floor):
            break
        low = high
    return floor, top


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
        out[i] = mvc_at(point, limit, values, active, hint)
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
def switch_function(table, limit, s, step, known_mvc):
    """Δ(s) = s̈_mvc/ṡ_mvc − dṡ_mvc/ds at every s (N,), the derivative by central differences of
    half-width ``step`` (clipped to [0, 1]); see switching_robust.MvcAnalysis.switch_function.
    ``limit`` (R,); ``known_mvc`` (N,) is the MVC at s where the caller has it already
    (:func:`mvc_of_blocks`), or empty. NaN where the MVC is not > 0 (0/0) or is NaN. Shape (N,)."""
    rows = table.rows
    out = np.empty(s.size)
    point = np.empty((6, rows))
    values, active, hint = np.empty((8, rows)), np.empty(rows, dtype=np.bool_), np.full(2, -1)  # mvc_at's
    for i in range(s.size):
        left, right = min(max(s[i] - step, 0.0), 1.0), min(max(s[i] + step, 0.0), 1.0)
        point_at(table, left, point)
        mvc_left = mvc_at(point, limit, values, active, hint)
        point_at(table, right, point)
        mvc_right = mvc_at(point, limit, values, active, hint)
        point_at(table, s[i], point)
        mvc = known_mvc[i] if known_mvc.size == s.size else mvc_at(point, limit, values, active, hint)
        scale = inertia_scale(point)
        upper = np.inf
        for j in range(rows):
            if bounds_acceleration(point[0, j], scale):
                upper = min(upper, at_bound(point, limit, j, 1.0 if point[0, j] > 0.0 else -1.0, mvc * mvc))
        # Where the MVC is 0 (rest inadmissible: the admissible speeds have a floor) s̈_mvc/ṡ_mvc is
        # 0/0: Δ is undefined (NaN), not a division error that would end the search.
        out[i] = upper / mvc - (mvc_right - mvc_left) / max(right - left, 1e-300) if mvc > 0.0 else np.nan
    return out


@numba.njit(cache=True)
def band_values(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, s):
    """The lowest band of admissible ṡ at every s (N,) (:func:`admissible_band`), the table's
    arrays unpacked, ``limit`` (R,): (floor, top), each shape (N,); the floor is 0 where rest is
    admissible, the top the MVC."""
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    floor, top = np.empty(s.size), np.empty(s.size)
    point = np.empty((6, rows))
    values, active, hint = np.empty((8, rows)), np.empty(rows, dtype=np.bool_), np.full(2, -1)
    for i in range(s.size):
        point_at(table, s[i], point)
        mvc_at(point, limit, values, active, hint)  # each row's s̈ bounds into values, active
        floor[i], top[i] = admissible_band(point, limit, values, active)
    return floor, top


@numba.njit(cache=True)
def switch_values(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, s, step, known_mvc):
    """:func:`switch_function` with the table's arrays unpacked."""
    return switch_function(PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof), limit, s, step,
                           known_mvc)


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


