"""The Dormand–Prince 5(4) step of a branch, integrated in s with state (b, t) = (ṡ², time).

Along a branch one row j is held at a limit (``sign`` × limit_j), which gives s̈ at every
(s, b): db/ds = 2 s̈ and dt/ds = ±1/ṡ (:func:`slope`). The step evaluates only that row at its
stages; its end, where the events are judged, gets every row (:func:`rk_step`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.rows import at_bound
from toppbench.methods.phase_plane.kernels.table import piece_of, point_on_piece, row_at_three

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart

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
MIDPOINT_WEIGHTS = np.array([4065621663.0 / 40671770624.0, 0.0, 654639025.0 / 1668178092.0,
                             -2135356325.0 / 61007655936.0, 2686504239.0 / 40671770624.0,
                             -1357103891.0 / 26690849472.0, 8707619.0 / 317748208.0])
"""The step's value at its middle from its own seven stages (a continuous extension, see
:func:`midpoint`): weights that satisfy every order condition up to order 4 at θ = 1/2 with the
second weight 0 (the conditions leave one weight free), the free one making the order-5
conditions' residual least (at most 4e-4): exact rationals of the tableau, checked by
tests/test_methods/test_kernels_midpoint.py."""


@numba.njit(cache=True)
def slope(point, limit, row, sign, b, direction):
    """(db/ds, dt/ds) with row ``row`` held at ``sign`` × its limit, at ṡ² = b."""
    sdd = at_bound(point, limit, row, sign, b)
    return 2.0 * sdd, direction / math.sqrt(max(b, 1e-300))


@numba.njit(cache=True)
def _slope_of(a, b, c, d, e, limit, sign, speed_squared, direction):
    """:func:`slope` from one row's coefficients, bitwise as at_bound and row_value compute it."""
    sd = math.sqrt(max(speed_squared, 0.0))
    sdd = (sign * limit - (a * 0.0 + b * speed_squared + c * sd + d + e)) / a
    return 2.0 * sdd, direction / math.sqrt(max(speed_squared, 1e-300))


@numba.njit(cache=True)
def rk_step(table, limit, direction, friction, row, sign, start, h, point, stage_b, stage_t, full_end=True):
    """One Dormand–Prince step of size h from ``start`` (a StepStart) with row ``row`` held.

    It runs at every step: it takes the arrays it reads and no more (numba counts a reference to
    every array argument at each call, the arrays inside a tuple argument too).

    Parameters
    ----------
    table : PathTableArrays
        The path table.
    limit : np.ndarray
        Shape (R,): the rows' limits.
    direction : int
        +1 (forward in s) or -1 (backward).
    friction : bool
        Whether any joint has Coulomb friction (else the end's dq/ds is not summed).
    row, sign : int, float
        The row held at ``sign`` × its limit.
    start : StepStart
        (s, b, t) and the first stage (db/ds, dt/ds) there.
    h : float
        The step in s (signed).
    point : np.ndarray
        Shape (6, R), written: the table at s + h (every row if ``full_end``, else the held one).
    stage_b, stage_t : np.ndarray
        Shape (7,) each, written: the stages' slopes (the 7th at the step's end, FSAL).

    Returns
    -------
    (float, float, float, float)
        b and t at s + h, and their error estimates.
    """
    s0, b0, t0 = start.s, start.b, start.t
    stage_b[0], stage_t[0] = start.slope_b, start.slope_t
    # The stages' s are known before their slopes: the held row three points at a time.
    a1, b1_, c1, d1, e1, _, a2, b2, c2, d2, e2, _, a3, b3, c3, d3, e3, _ = row_at_three(
        table, s0 + _C[1] * h, s0 + _C[2] * h, s0 + _C[3] * h, row)
    a4, b4, c4, d4, e4, _, a5, b5, c5, d5, e5, _, a6, b6, c6, d6, e6, g6 = row_at_three(
        table, s0 + _C[4] * h, s0 + _C[5] * h, s0 + h, row)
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
        point_on_piece(table, piece_of(table.breaks, s0 + h), s0 + h, friction, point)
    else:
        point[0, row], point[1, row], point[2, row], point[3, row], point[4, row] = a6, b6, c6, d6, e6
        if row < table.dof:
            point[5, row] = g6
    stage_b[6], stage_t[6] = slope(point, limit, row, sign, b1, direction)
    eb, et = 0.0, 0.0
    for j in range(7):
        eb += h * _E[j] * stage_b[j]
        et += h * _E[j] * stage_t[j]
    return b1, t1, eb, et


@numba.njit(cache=True)
def midpoint(b0, t0, h, stage_b, stage_t):
    """(b, t) at the middle of a step of size h from (b0, t0), from the step's seven stage slopes
    (:data:`MIDPOINT_WEIGHTS`, shape (7,) each): fourth order, for a few multiply-adds."""
    b_mid, t_mid = b0, t0
    for j in range(7):
        b_mid += h * MIDPOINT_WEIGHTS[j] * stage_b[j]
        t_mid += h * MIDPOINT_WEIGHTS[j] * stage_t[j]
    return b_mid, t_mid
