"""The switching-point search's root finding (Brent's method) and singular points, compiled.

The search of :class:`toppbench.methods.switching_robust.MvcAnalysis` finds roots on the table
(the s* where a joint's inertia term m_j changes sign, the s where Δ turns, the b = ṡ² of an
arc's start next to a singular point). Here they run in compiled code: Brent's method
(:func:`brent_begin`, :func:`brent_next`) in reverse communication (the caller evaluates the
function, so one implementation serves every function), with the same iterates as
``scipy.optimize.brentq`` (the same bracketing, interpolation and step rules, in the same
floating-point operations), so the roots are bitwise scipy's; and the singular points' limiting
acceleration, curvature and arc starts in the same arithmetic as the Python forms they replace.

Python's ``x ** 2`` on a float is the C library's ``pow``, which is not always ``x * x`` (they
differ in about one case in a thousand); the compiler turns ``pow(x, 2.0)`` with a constant
exponent into ``x * x``, so the kernels that must reproduce a Python power take their exponents
as an argument (``exponents`` = :data:`EXPONENTS`), unknown at compile time.

Outcomes of a root finding: BRENT_CONTINUE (evaluate the function at the returned x and call
:func:`brent_next`), BRENT_CONVERGED, BRENT_SIGN (no sign change between the ends), BRENT_MAXITER
(not converged), BRENT_NAN (a NaN function value); where scipy raises (ValueError for BRENT_SIGN
and BRENT_NAN, RuntimeError for BRENT_MAXITER) :func:`raise_for` raises the same.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.mvc import mvc_point, switch_function
from toppbench.methods.phase_plane.kernels.rows import bounds_acceleration, inertia_scale
from toppbench.methods.phase_plane.kernels.settings import PathTableArrays
from toppbench.methods.phase_plane.kernels.table import point_at, table_column

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart

BRENT_CONTINUE, BRENT_CONVERGED, BRENT_SIGN, BRENT_MAXITER, BRENT_NAN = 0, 1, 2, 3, 4
SINGULAR_DEGENERATE = 5  # the limiting acceleration's denominator is 0 at the singular point
BRENT_MAXITER_DEFAULT = 100  # scipy.optimize.brentq's default
BRENT_RTOL_DEFAULT = 4.0 * np.finfo(float).eps  # scipy.optimize.brentq's default (and least) rtol
EXPONENTS = np.array([2.0, 3.0])
"""The exponents of the Python powers the kernels reproduce (see the module docstring)."""

# The fields of a Brent state (an array (BRENT_STATE_SIZE,)): the previous iterate, the current
# one (the best so far) and the point that brackets the root with it, their function values,
# the step before last and the last step, the tolerances, the function evaluations so far and
# their bound.
_PRE, _CUR, _BLK, _F_PRE, _F_CUR, _F_BLK, _S_PRE, _S_CUR, _XTOL, _RTOL, _CALLS, _MAXITER = range(12)
BRENT_STATE_SIZE = 12


@numba.njit(cache=True)
def _signbit(x):
    return math.copysign(1.0, x) < 0.0


@numba.njit(cache=True)
def brent_begin(state, a, b, f_a, f_b, xtol, rtol, maxiter):
    """Start Brent's method on [a, b] with f(a) = ``f_a`` and f(b) = ``f_b``.

    Parameters
    ----------
    state
        Shape (BRENT_STATE_SIZE,), written.
    a, b, f_a, f_b
        The bracket and the function's values at its ends (a first, as brentq evaluates them).
    xtol, rtol, maxiter
        As ``scipy.optimize.brentq``'s: the root is within ``xtol + rtol |x|``; at most
        ``maxiter`` evaluations after the ends.

    Returns
    -------
    (int, float)
        The outcome and x: with BRENT_CONTINUE the next point to evaluate (pass its value to
        :func:`brent_next`), with BRENT_CONVERGED the root.
    """
    if math.isnan(f_a) or math.isnan(f_b):
        return BRENT_NAN, math.nan
    if f_a == 0.0:
        return BRENT_CONVERGED, a
    if f_b == 0.0:
        return BRENT_CONVERGED, b
    if _signbit(f_a) == _signbit(f_b):
        return BRENT_SIGN, math.nan
    state[:] = 0.0
    state[_PRE], state[_CUR], state[_F_PRE], state[_F_CUR] = a, b, f_a, f_b
    state[_XTOL], state[_RTOL], state[_MAXITER] = xtol, rtol, maxiter
    return _brent_step(state)


@numba.njit(cache=True)
def brent_next(state, f_x):
    """Continue Brent's method.

    Parameters
    ----------
    state
        Shape (BRENT_STATE_SIZE,), from :func:`brent_begin`; updated.
    f_x
        f at the x last returned (with BRENT_CONTINUE).

    Returns
    -------
    (int, float)
        As :func:`brent_begin`.
    """
    if math.isnan(f_x):
        return BRENT_NAN, state[_CUR]
    state[_F_CUR] = f_x
    return _brent_step(state)


@numba.njit(cache=True)
def _brent_step(state):
    """One iteration of Brent's method from the state with f known at the current point."""
    if state[_CALLS] >= state[_MAXITER]:
        return BRENT_MAXITER, state[_CUR]
    state[_CALLS] += 1.0
    pre, cur, blk = state[_PRE], state[_CUR], state[_BLK]
    f_pre, f_cur, f_blk = state[_F_PRE], state[_F_CUR], state[_F_BLK]
    s_pre, s_cur = state[_S_PRE], state[_S_CUR]
    xtol, rtol = state[_XTOL], state[_RTOL]
    if f_pre != 0.0 and f_cur != 0.0 and _signbit(f_pre) != _signbit(f_cur):
        # The root lies between the last two iterates: the previous one brackets it now.
        blk, f_blk = pre, f_pre
        s_pre = cur - pre
        s_cur = s_pre
    if abs(f_blk) < abs(f_cur):
        # Keep the point of smaller |f| as the current one.
        pre, cur, blk = cur, blk, cur
        f_pre, f_cur, f_blk = f_cur, f_blk, f_cur
    tolerance = (xtol + rtol * abs(cur)) / 2.0
    bisection = (blk - cur) / 2.0
    if f_cur == 0.0 or abs(bisection) < tolerance:
        state[_PRE], state[_CUR], state[_BLK] = pre, cur, blk
        return BRENT_CONVERGED, cur
    if abs(s_pre) > tolerance and abs(f_cur) < abs(f_pre):
        if pre == blk:
            # Two distinct points: the secant step.
            trial = -f_cur * (cur - pre) / (f_cur - f_pre)
        else:
            # Three: inverse quadratic interpolation.
            slope_pre = (f_pre - f_cur) / (pre - cur)
            slope_blk = (f_blk - f_cur) / (blk - cur)
            trial = -f_cur * (f_blk * slope_blk - f_pre * slope_pre) / (slope_blk * slope_pre * (f_blk - f_pre))
        if 2.0 * abs(trial) < min(abs(s_pre), 3.0 * abs(bisection) - tolerance):
            # The interpolation shrinks the bracket fast enough: take it.
            s_pre, s_cur = s_cur, trial
        else:
            s_pre, s_cur = bisection, bisection
    else:
        s_pre, s_cur = bisection, bisection
    pre, f_pre = cur, f_cur
    if abs(s_cur) > tolerance:
        cur += s_cur
    else:
        cur += tolerance if bisection > 0.0 else -tolerance
    state[_PRE], state[_CUR], state[_BLK] = pre, cur, blk
    state[_F_PRE], state[_F_CUR], state[_F_BLK] = f_pre, f_cur, f_blk
    state[_S_PRE], state[_S_CUR] = s_pre, s_cur
    return BRENT_CONTINUE, cur


@numba.njit(cache=True)
def column_root(breaks, mid, half, coef, column, a, b, xtol, rtol, maxiter):
    """Brent's method on table column ``column`` (:func:`~.table.table_column`) in [a, b].

    Parameters
    ----------
    breaks, mid, half, coef
        The table (:class:`toppbench.methods.phase_plane.PathTable`): (P + 1,), (P,), (P,),
        (P, degree + 1, columns).
    column, a, b, xtol, rtol, maxiter
        The column (a row's s̈ coefficient a_j is column j), the bracket, the tolerances and
        the bound on evaluations, as :func:`brent_begin`'s.

    Returns
    -------
    (int, float)
        The outcome (BRENT_CONVERGED or a failure) and the root.
    """
    state = np.empty(BRENT_STATE_SIZE)
    code, x = brent_begin(state, a, b, table_column(breaks, mid, half, coef, a, column),
                          table_column(breaks, mid, half, coef, b, column), xtol, rtol, maxiter)
    while code == BRENT_CONTINUE:
        code, x = brent_next(state, table_column(breaks, mid, half, coef, x, column))
    return code, x


@numba.njit(cache=True)
def switch_value(table, limit, s, step):
    """Δ at one s (:func:`~toppbench.methods.phase_plane.kernels.mvc.switch_function` of one sample, bitwise):
    ``limit`` (R,), the central differences' half-width ``step``. A float, NaN where the MVC at s
    is 0 (a root finding on Δ then ends BRENT_NAN, no division error)."""
    return switch_function(table, limit, np.array([s]), step, np.zeros(0))[0]


@numba.njit(cache=True)
def switch_root(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, step, a, b, xtol, rtol, maxiter):
    """Brent's method on Δ (:func:`switch_value`, central differences of half-width ``step``) in
    [a, b]: the table's arrays unpacked (see :class:`~toppbench.methods.phase_plane.kernels.settings.PathTableArrays`),
    ``limit`` (R,), the rest as :func:`brent_begin`'s. Returns (outcome, root) as :func:`column_root`."""
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    state = np.empty(BRENT_STATE_SIZE)
    f_a, f_b = switch_value(table, limit, a, step), switch_value(table, limit, b, step)
    code, x = brent_begin(state, a, b, f_a, f_b, xtol, rtol, maxiter)
    while code == BRENT_CONTINUE:
        code, x = brent_next(state, switch_value(table, limit, x, step))
    return code, x


@numba.njit(cache=True)
def _sign(x):
    """numpy's sign: -1, 0, 1, NaN for NaN."""
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x  # ±0 or NaN


@numba.njit(cache=True)
def singular_joints(table, limit, a, b, xtol, rtol, maxiter):
    """The joints whose m_j changes sign in [a, b] and bound the MVC at its zero s*_j: the
    compiled form of ``MvcAnalysis.singular_joints``'s search (the same decisions bitwise).

    Returns
    -------
    (int, np.ndarray, np.ndarray)
        The outcome (BRENT_CONVERGED, or the first failure of a root finding, in joint order),
        the roots s*_j (rows,) (NaN where m_j keeps its sign) and the mask (rows,) of the joints
        that bound the MVC there (the velocity-only bound of row j, a_j = 0, is the MVC).
    """
    rows = table.rows
    at_a, at_b, point = np.empty((6, rows)), np.empty((6, rows)), np.empty((6, rows))
    point_at(table, a, at_a)
    point_at(table, b, at_b)
    roots = np.full(rows, np.nan)
    kept = np.zeros(rows, dtype=np.bool_)
    for j in range(rows):
        sign_a, sign_b = _sign(at_a[0, j]), _sign(at_b[0, j])
        if sign_a == sign_b:
            continue
        code, s_star = column_root(table.breaks, table.mid, table.half, table.coef, j, a, b, xtol, rtol, maxiter)
        if code != BRENT_CONVERGED:
            return code, roots, kept
        roots[j] = s_star
        point_at(table, s_star, point)
        alone = mvc_point(point, limit)
        if math.isfinite(alone):
            rest = (point[0, j] * 0.0 + point[1, j] * (alone * alone) + point[2, j] * alone + point[3, j]
                    + point[4, j] * (1.0 if alone > 0.0 else 0.0))
            kept[j] = abs(abs(rest) - limit[j]) <= 1e-6 * limit[j]
    return BRENT_CONVERGED, roots, kept


@numba.njit(cache=True)
def singular_joints_on(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, lows, highs, xtol, rtol,
                       maxiter):
    """:func:`singular_joints` on each interval [lows_i, highs_i], ``lows`` and ``highs`` (K,),
    the table's arrays unpacked, ``limit`` (R,).

    Returns
    -------
    (np.ndarray, np.ndarray, np.ndarray)
        Outcomes (K,) int, roots (K, rows) and masks (K, rows) bool: row i is what
        :func:`singular_joints` gives for interval i.
    """
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    codes = np.empty(lows.size, dtype=np.int64)
    roots = np.empty((lows.size, rows))
    kept = np.empty((lows.size, rows), dtype=np.bool_)
    for i in range(lows.size):
        codes[i], roots[i], kept[i] = singular_joints(table, limit, lows[i], highs[i], xtol, rtol, maxiter)
    return codes, roots, kept


@numba.njit(cache=True)
def switch_turns(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, step, s, margin):
    """Whether Δ turns from + to − across each s, ``s`` (K,): Δ(s − margin) > 0 >= Δ(s + margin)
    (False where either is NaN), Δ as :func:`switch_value` with half-width ``step``; the table's
    arrays unpacked, ``limit`` (R,). Bool, shape (K,)."""
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    out = np.zeros(s.size, dtype=np.bool_)
    for i in range(s.size):
        if switch_value(table, limit, s[i] - margin, step) > 0.0:
            out[i] = 0.0 >= switch_value(table, limit, s[i] + margin, step)
    return out


@numba.njit(cache=True)
def _start_quadratics(point, limit):
    """phase_plane.bound_quadratics of one point, moving and at rest, in its arithmetic: an
    array (7, rows) of upper and lower constants (moving), the same at rest, the linear and the
    quadratic terms, and the active mask (1.0 or 0.0)."""
    rows = limit.size
    scale = inertia_scale(point)
    out = np.empty((7, rows))
    for j in range(rows):
        a = point[0, j]
        active = bounds_acceleration(point[0, j], scale)
        safe = a if active else 1.0
        sign = 1.0 if safe > 0.0 else (-1.0 if safe < 0.0 else safe)
        for block, moving in ((0, 1.0), (2, 0.0)):
            offset = point[3, j] + point[4, j] * moving
            out[block, j] = (sign * limit[j] - offset) / safe
            out[block + 1, j] = (-sign * limit[j] - offset) / safe
        out[4, j] = -point[2, j] / safe
        out[5, j] = -point[1, j] / safe
        out[6, j] = 1.0 if active else 0.0
    return out


@numba.njit(cache=True)
def _own_acceleration(quadratics, b, braking):
    """The arc's own s̈ at ṡ² = b: the largest lower bound of the active rows for the braking
    arc, the least upper one for the accelerating arc (as MvcAnalysis._singular_start's ``own``;
    NaN if a bound is NaN, ∓inf if no row is active)."""
    speed = math.sqrt(max(b, 0.0))
    constant = 0 if speed > 0.0 else 2  # moving, or at rest
    best = -np.inf if braking else np.inf
    for j in range(quadratics.shape[1]):
        if quadratics[6, j] == 0.0:
            continue
        value = quadratics[constant + (1 if braking else 0), j] + quadratics[4, j] * speed + quadratics[5, j] * (
            speed * speed)
        if math.isnan(value):
            return math.nan
        best = max(best, value) if braking else min(best, value)
    return best


@numba.njit(cache=True)
def _start_mismatch(quadratics, b, b0, x, accel):
    """b − b0 − x (s̈* + s̈(b)): zero at the arc's start (see :func:`singular_start`)."""
    return b - b0 - x * (accel + _own_acceleration(quadratics, b, x < 0.0))


@numba.njit(cache=True)
def singular_start(table, limit, s_star, sd_squared, accel, curvature, x, xtol, rtol):
    """An arc's start at s* + x: MvcAnalysis._singular_start on the table, in its arithmetic.

    Parameters
    ----------
    table
        The path table (:class:`~toppbench.methods.phase_plane.kernels.settings.PathTableArrays`).
    limit
        Shape (R,).
    s_star, sd_squared, accel, curvature, x
        The singular point, ṡ*² (as Python's power gives it), s̈*, b2 and the offset of the
        start (x < 0: the braking arc's).
    xtol, rtol
        The tolerances of b (Brent's method).

    Returns
    -------
    (int, float, float)
        The outcome of the root finding (BRENT_CONVERGED also where no root is bracketed: the
        start is then the second-order guess), b = ṡ² and the arc's own s̈ there.
    """
    point = np.empty((6, table.rows))
    point_at(table, s_star + x, point)
    quadratics = _start_quadratics(point, limit)
    braking = x < 0.0
    b0, guess = sd_squared, sd_squared + 2.0 * accel * x + curvature * x * x
    width = max(abs(curvature) * x * x, 1e-14 * b0)
    state = np.empty(BRENT_STATE_SIZE)
    for _ in range(12):  # widen the bracket around the guess (the arc's s̈ is 0/0-sensitive to b)
        low, high = guess - width, guess + width
        f_low, f_high = _start_mismatch(quadratics, low, b0, x, accel), _start_mismatch(quadratics, high, b0, x, accel)
        if np.isfinite(f_low) and np.isfinite(f_high) and f_low * f_high <= 0.0 and low > 0.0:
            code, b = brent_begin(state, low, high, f_low, f_high, xtol, rtol, BRENT_MAXITER_DEFAULT)
            while code == BRENT_CONTINUE:
                code, b = brent_next(state, _start_mismatch(quadratics, b, b0, x, accel))
            return code, b, _own_acceleration(quadratics, b, braking)
        width *= 4.0
    return BRENT_CONVERGED, guess, _own_acceleration(quadratics, guess, braking)


@numba.njit(cache=True)
def singular_arcs(breaks, mid, half, coef, moving_coefficient, rows, dof, limit, j, s_star, step, xtol, rtol,
                  exponents):
    """The singular point s* of joint j on the table: MvcAnalysis.singular_point's limiting
    acceleration, its _singular_curvature and both _singular_start, in their arithmetic.

    Parameters
    ----------
    breaks, mid, half, coef, moving_coefficient, rows, dof
        The table's arrays unpacked (:class:`~toppbench.methods.phase_plane.kernels.settings.PathTableArrays`).
    limit
        Shape (R,).
    j, s_star, step
        The joint, its zero of m_j, the arcs' path step (``singular_step``).
    xtol, rtol
        The tolerances of the starts' b = ṡ² (Brent's method).
    exponents
        :data:`EXPONENTS` (Python's powers; see the module docstring).

    Returns
    -------
    (int, np.ndarray)
        The outcome (BRENT_CONVERGED; SINGULAR_DEGENERATE where the limiting acceleration's
        denominator is 0; or a start's root-finding failure) and an array (7,): ṡ*, s̈*, b2
        (the curvature), b and s̈ of the braking arc's start, the same of the accelerating one's.
    """
    table = PathTableArrays(breaks, mid, half, coef, moving_coefficient, rows, dof)
    two, three = exponents[0], exponents[1]
    out = np.full(7, np.nan)
    h1, h2 = 1e-6, 1e-4  # first derivatives as in singular_point; second ones need the wider step
    point = np.empty((6, rows))
    point_at(table, min(max(s_star, 0.0), 1.0), point)
    sd = mvc_point(point, limit)
    out[0] = sd
    # (f(s* − h1), f(s*), f(s* + h1), f(s* − h2), f(s* + h2)) of the coefficients a, b, c, d, e of row j.
    samples = np.empty((5, 5))
    for k, s in enumerate((s_star - h1, s_star, s_star + h1, s_star - h2, s_star + h2)):
        point_at(table, s, point)
        for name in range(5):
            samples[k, name] = point[name, j]
    first = np.empty(5)
    for name in range(5):
        first[name] = (samples[2, name] - samples[0, name]) / (2 * h1)
    sd_squared = math.pow(sd, two)
    numerator = first[1] * sd_squared + first[2] * sd + first[3] + first[4]
    denominator = first[0] + 2.0 * samples[1, 1] + samples[1, 2] / sd
    if denominator == 0.0:
        return SINGULAR_DEGENERATE, out
    accel = -numerator / denominator
    out[1] = accel
    # _singular_curvature: (f, f', f''/2) of each coefficient at s*.
    second = np.empty(5)
    for name in range(5):
        second[name] = (samples[4, name] - 2.0 * samples[1, name] + samples[3, name]) / (2 * math.pow(h2, two))
    m2 = second[0]
    n0, n1, n2 = samples[1, 1], first[1], second[1]
    p0, p1, p2 = samples[1, 2], first[2], second[2]
    r2, c2 = second[3], second[4]
    b1 = 2.0 * accel
    coefficient = first[0] + n0 + p0 / (2.0 * sd)
    curvature = 0.0
    if coefficient != 0.0:
        rest = (0.5 * m2 * b1 + n1 * b1 + n2 * sd_squared - p0 * math.pow(b1, two) / (8.0 * math.pow(sd, three))
                + p1 * b1 / (2.0 * sd) + p2 * sd + r2 + c2)
        curvature = -rest / coefficient
    out[2] = curvature
    for k, side in ((3, -1.0), (5, 1.0)):
        code, b, own = singular_start(table, limit, s_star, sd_squared, accel, curvature, side * step, xtol, rtol)
        if code != BRENT_CONVERGED:
            return code, out
        out[k], out[k + 1] = b, own
    return BRENT_CONVERGED, out


def raise_for(code: int, where: str) -> None:
    """Raise what ``scipy.optimize.brentq`` raises for a failed outcome ``code`` (nothing for
    BRENT_CONVERGED): ValueError (no sign change, a NaN value), RuntimeError (not converged)."""
    if code == BRENT_CONVERGED:
        return
    if code == BRENT_SIGN:
        raise ValueError(f"{where}: f(a) and f(b) must have different signs")
    if code == BRENT_NAN:
        raise ValueError(f"{where}: the function value is NaN; solver cannot continue")
    if code == BRENT_MAXITER:
        raise RuntimeError(f"{where}: failed to converge after {BRENT_MAXITER_DEFAULT} iterations")
    raise ValueError(f"{where}: unknown root-finding outcome {code}")
