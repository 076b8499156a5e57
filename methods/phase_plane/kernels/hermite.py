"""Knot curves and the Hermite time law: cubic Hermite interpolation of b = ṡ² between knots.

A knot curve is knots s (K,) increasing, b = ṡ² there (K,), and one-sided slopes db/ds at the
start and the end of each interval (K - 1,) each (see :class:`toppbench.methods.phase_plane.integrator.KnotCurve`).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from toppbench.methods import compilation

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart


@numba.njit(cache=True)
def hermite(s_knots, b_knots, db_start, db_end, s):
    """b at s on a knot curve (knots ``s_knots``, ``b_knots`` (K,), slopes ``db_start``,
    ``db_end`` (K - 1,)); the interval of s clipped to the curve's. A float."""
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
    """:func:`hermite` at every s (N,): shape (N,)."""
    out = np.empty(s.size)
    for i in range(s.size):
        out[i] = hermite(s_knots, b_knots, db_start, db_end, s[i])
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
