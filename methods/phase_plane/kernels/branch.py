"""The branch integrator of the compiled engine: one branch of the phase plane, knot by knot.

A branch is integrated in s with state (b, t) = (ṡ², time since its start): db/ds = 2 s̈ and
dt/ds = ±1/ṡ, with s̈ from the row held at its limit (the determining row), by Dormand–Prince
5(4) steps (:mod:`~toppbench.methods.phase_plane.kernels.runge_kutta`) with error control. Every accepted
step is a knot, where s̈ comes exactly from the dynamics, and so is its middle: the knots make a
cubic Hermite profile in b whose error between the knots is controlled too (:func:`profile_error`).
A segment ends at an event (:mod:`~toppbench.methods.phase_plane.kernels.events`): another row takes over,
the row's inertia changes sign, a Coulomb kink; the branch ends at a stop (``StopKind``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.events import (
    END,
    EVENT_COULOMB,
    EVENT_ROW,
    EVENT_SIGN,
    KNOTS,
    MEET,
    MVC,
    SEGMENTS,
    SLOT_COULOMB,
    SLOT_INERTIA,
    SLOT_LIMIT,
    SLOT_MEET,
    SLOT_REST,
    STALL,
    UNDERFLOW,
    crossed,
    crossing_directions,
    event_values,
    first_crossing,
    inertia_slot,
    limit_slot,
    slot_bound,
    slot_count,
    slot_joint,
    slot_kind,
    slot_row,
)
from toppbench.methods.phase_plane.kernels.rows import at_bound, determining_row, holds_except, inertia_scale
from toppbench.methods.phase_plane.kernels.runge_kutta import midpoint, rk_step, slope
from toppbench.methods.phase_plane.kernels.settings import (
    ZERO_INERTIA,
    BranchContext,
    BranchSettings,
    BranchStart,
    MeetCurve,
    PathTableArrays,
    StepStart,
)
from toppbench.methods.phase_plane.kernels.table import column_at, point_at, row_at

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart

REST_FRACTION = 1e-9
"""b = ṡ² below this fraction of a branch's largest, where its steps underflow while it still
slows along its bound, is coming to rest (:func:`integrate_branch`)."""
HANDOVER_TOLERANCE = 1e-6
"""Relative agreement of the s̈ of the row that reaches its limit with the branch's s̈ at the
event, below which the event is a hand-over (it is one to round-off where the branch's s̈ is
exact)."""
SINGULAR_REACH = 1e-6
"""How far past a row's limit event the determining row's inertia may vanish for the event to
be that zero's (see :func:`_singular_point_ahead`): the reach over which a branch is carried
onto a zero-inertia point by its start slope."""
KNOT_CAPACITY = 1024
"""Knots a branch's arrays hold at first (they double as needed, up to ``max_knots``): most
branches take a few hundred knots, and arrays of max_knots each would be fresh memory maps,
costing more than such a branch."""
JUST_PAST = 1e-12
"""How far past an event (in s) the table is asked for what holds after it."""


# The rows of a branch's knot array (:func:`_new_knots`): per knot s, b, t; per interval (from
# the knot to the next) db/ds at its start and end, the determining row (an integer as a float)
# and its sign. One array: grown, passed and cut as one.
KNOT_S, KNOT_B, KNOT_T, DB_START, DB_END, KNOT_ROW, KNOT_SIGN = range(7)


@numba.njit(cache=True)
def _new_knots(capacity):
    return np.empty((7, capacity))


@numba.njit(cache=True)
def _grown(knots, used, capacity):
    """A copy of ``knots`` (7, C) with room for ``capacity`` knots, its first ``used`` kept."""
    out = np.empty((7, capacity))
    for row in range(7):
        for i in range(used):
            out[row, i] = knots[row, i]
    return out


@numba.njit(cache=True, inline="always")
def _set_knot(knots, i, s, b, t):
    knots[KNOT_S, i], knots[KNOT_B, i], knots[KNOT_T, i] = s, b, t


@numba.njit(cache=True, inline="always")
def _just_past(s, direction):
    return min(max(s + direction * JUST_PAST, 0.0), 1.0)


@numba.njit(cache=True, inline="always")
def _time_leaving_rest(t, h, b1):
    """t after a step of size h from rest to ṡ² = b1: ṡ = sqrt(2 s̈ Δs) to first order."""
    return t + 2.0 * abs(h) / math.sqrt(max(b1, 1e-300))


@numba.njit(cache=True, inline="always")
def _error_factor(err):
    """The step's factor after a Dormand–Prince error ``err`` (relative to its tolerance)."""
    return max(0.2, 0.9 * err ** -0.2) if np.isfinite(err) else 0.2


@numba.njit(cache=True, inline="always")
def _profile_factor(err):
    """The step's factor after a profile error ``err`` (relative to its tolerance)."""
    return max(0.2, 0.9 * err ** (-1.0 / 3.0)) if np.isfinite(err) else 0.2


@numba.njit(cache=True, inline="always")
def _step_error(start, h, b1, t1, eb, et, settings):
    """(t at the step's end, its error relative to the tolerances, <= 1: accepted) of a
    Dormand–Prince step of size h from ``start`` to b1, t1 with error estimates eb, et. From rest
    the time is carried analytically."""
    b, t = start.b, start.t
    if b <= 0.0:
        t1, et = _time_leaving_rest(t, h, b1), 0.0
    err = max(abs(eb) / (settings.atol + settings.rtol * max(abs(b), abs(b1))),
              abs(et) / (settings.atol + settings.rtol * max(abs(t), abs(t1))))
    return t1, err


@numba.njit(cache=True, inline="always")
def _next_step(h, err, err_profile, direction, max_step):
    """The step after an accepted one of size h, grown at most fivefold and to ``max_step``."""
    grow = min(5.0, max(0.2, 0.9 * err ** -0.2)) if err > 0.0 else 5.0
    if err_profile > 0.0:
        grow = min(grow, max(0.2, 0.9 * err_profile ** (-1.0 / 3.0)))
    h *= grow
    return direction * min(abs(h), max_step)


@numba.njit(cache=True, inline="always")
def _limited_step(breaks, s, h, direction, s_end):
    """(h, last): the step cut at the branch's far end (last) or at the table's next breakpoint
    (the path's waypoints, where the third derivative of q jumps: a Hermite interval across one
    would hold a kink of ds̈/ds), as the knot will really take it (s + h rounds)."""
    last = direction * (s + h - s_end) >= 0.0
    if last:
        return s_end - s, last
    k = np.searchsorted(breaks, s, side="right") if direction > 0 else np.searchsorted(breaks, s) - 1
    if 0 < k < breaks.size - 1 and direction * (s + h - breaks[k]) > 0.0:
        h = breaks[k] - s
    return (s + h) - s, last


@numba.njit(cache=True)
def _underflow_stop(context, knots, n, s, b, row, sign, s_end, scratch):
    """The stop where the step underflows: END at the far end; STALL where b is a vanishing
    fraction of the branch's largest and still falls along the bound (coming to rest, t' = 1/ṡ
    grows without bound, so the steps shrink to nothing before b reaches 0); else UNDERFLOW."""
    if abs(s - s_end) <= 1e-15:
        return END
    point_at(context.table, s, scratch)
    falling = context.direction * at_bound(scratch, context.limit, row, sign, b) < 0.0
    if b <= REST_FRACTION * np.max(knots[KNOT_B, :n]) and falling:
        return STALL
    return UNDERFLOW


@numba.njit(cache=True)
def profile_error(point, limit, b, b1, b_mid, slope_start, slope_end, h, rtol, profile_tolerance):
    """The profile control of a step of size h from b to b1 (slopes db/ds at its ends), whose
    own middle (its continuous extension) is b_mid, with the table at its end in ``point`` (6, R),
    ``limit`` (R,): the rows' error of the cubic Hermite on the step's halves relative to
    ``profile_tolerance`` (<= 1: accepted).

    The cubic Hermite over the whole step H misses b_mid by δ, so b⁽⁴⁾ ≈ 384 δ / H⁴, and the two
    cubics on the halves (h = H/2) miss s̈ by at most b⁽⁴⁾ h³/(144 √3) ≈ 0.096 δ / h; times
    max_k |a_k|/limit_k that is the rows' error. It is no finer than the knots' own b can make
    it: their round-off leaves δ, and their ``rtol`` the tolerance where the ṡ² term is far
    beyond the limits (a start at 1e6 1/s)."""
    weight, speed_term = 0.0, 0.0
    for k in range(limit.size):
        weight = max(weight, abs(point[0, k]) / limit[k])
        speed_term = max(speed_term, abs(point[1, k]) * max(b, b1) / limit[k])
    cubic_mid = 0.5 * (b + b1) + 0.125 * h * (slope_start - slope_end)
    floor = max(profile_tolerance, rtol * speed_term)
    miss = max(abs(b_mid - cubic_mid) - 16.0 * 2.2e-16 * max(abs(b), abs(b1), abs(b_mid)), 0.0)
    return 0.096 * miss / (0.5 * abs(h)) * weight / floor


@numba.njit(cache=True)
def _inertia_zero_ahead(table, row, s, direction, reach):
    """The zero of row ``row``'s inertia a in [s, s + direction × reach] (clipped to [0, 1]) where
    a changes sign there, by bisection on the table's column of a; NaN if it keeps its sign."""
    far = min(max(s + direction * reach, 0.0), 1.0)
    m_near = column_at(table, s, row)
    if m_near == 0.0:
        return s
    if m_near * column_at(table, far, row) > 0.0:
        return np.nan
    near = s
    for _ in range(200):
        middle = 0.5 * (near + far)
        if middle == near or middle == far:
            break
        if column_at(table, middle, row) * m_near > 0.0:
            near = middle
        else:
            far = middle
    return far


@numba.njit(cache=True)
def _singular_point_ahead(context, point, row, sign, slot, start, h_event, b1):
    """Where a row's limit event (``slot``) at s + h_event is a zero of the determining row's
    inertia instead, the zero (else NaN). Just before such a zero the other row "reaching its
    limit" is judged with the branch's s̈, 0/0 noise there (δs̈ ~ δb n/a): where that row would
    take over with another s̈ than the branch has, it is no hand-over, and a zero within
    SINGULAR_REACH ahead is where the branch goes on to, a singular point."""
    limit = context.limit
    now = at_bound(point, limit, row, sign, b1)
    taking_over = at_bound(point, limit, slot_row(slot), slot_bound(slot), b1)
    if abs(taking_over - now) <= HANDOVER_TOLERANCE * max(1.0, abs(now), abs(taking_over)):
        return np.nan
    s_zero = _inertia_zero_ahead(context.table, row, start.s + h_event, context.direction, SINGULAR_REACH)
    if not math.isnan(s_zero) and 0.0 < context.direction * (s_zero - start.s) <= SINGULAR_REACH:
        return s_zero
    return np.nan


@numba.njit(cache=True)
def _carried(context, start, h_event, point):
    """(b, t, s) carried over h_event by the start slopes (the table there into ``point``)."""
    b1, t1, s1 = start.b + h_event * start.slope_b, start.t + h_event * start.slope_t, start.s + h_event
    point_at(context.table, s1, point)
    return b1, t1, s1


@numba.njit(cache=True)
def _step_to_event(context, row, sign, start, h, slot, sigma, point, stage_b, stage_t, scratch, half_b, half_t,
                   settings):
    """The step cut short at the first event (``slot`` at s + σ h): (accepted, b, t, s at its end,
    the event's slot, whether it ends on a zero of the row's inertia, the step to retry with
    where it is rejected by the profile control)."""
    rows, dof = context.table.rows, context.table.dof
    kind = slot_kind(slot, rows, dof)
    h_event = (start.s + sigma * h) - start.s
    if kind == SLOT_INERTIA and 0.0 < sigma and abs(h_event) <= 1e-6:
        # The row's s̈ is 0/0 at the zero, the step's last stages noise: the start slope carries.
        b1, t1, s1 = _carried(context, start, h_event, point)
        return True, b1, t1, s1, slot, True, h
    if not sigma > 0.0:
        point_at(context.table, start.s, point)
        return True, start.b, start.t, start.s, slot, False, h
    table, limit, direction, friction = context.table, context.limit, context.direction, context.friction
    b1, t1, _, _ = rk_step(table, limit, direction, friction, row, sign, start, h_event, point, stage_b, stage_t)
    singular_end = False
    if kind == SLOT_LIMIT and point[0, slot_row(slot)] != 0.0 and point[0, row] != 0.0:
        s_zero = _singular_point_ahead(context, point, row, sign, slot, start, h_event, b1)
        if not math.isnan(s_zero):
            slot, h_event, singular_end = inertia_slot(rows), s_zero - start.s, True
            b1, t1, s1 = _carried(context, start, h_event, point)
    if not singular_end and h_event != 0.0 and (kind == SLOT_LIMIT or kind == SLOT_MEET):
        # The step up to a row's limit or a meet is an interval of the profile too: the same control.
        b_mid, _, _, _ = rk_step(table, limit, direction, friction, row, sign, start, 0.5 * h_event, scratch, half_b,
                                 half_t, False)
        err = profile_error(point, limit, start.b, b1, b_mid, start.slope_b, stage_b[6], h_event,
                            settings.rtol, settings.profile_tolerance)
        if not err <= 1.0:
            return False, b1, t1, start.s, slot, singular_end, h_event * _profile_factor(err)
    if start.b <= 0.0:
        t1 = _time_leaving_rest(start.t, h_event, b1)
    if not singular_end:
        s1 = start.s + h_event
    return True, b1, t1, s1, slot, singular_end, h


@numba.njit(cache=True)
def _kink_end_slope(table, limit, direction, row, sign, s1, b1, scratch):
    """db/ds at the end of a step up to a Coulomb kink: with the friction sign from before it."""
    point_at(table, s1 - direction * JUST_PAST, scratch)
    return 2.0 * at_bound(scratch, limit, row, sign, b1)


@numba.njit(cache=True)
def _hand_over_slope(point, limit, knots, n, k, bound, b, row):
    """The last interval's end s̈ at a hand-over from ``row`` to row k (at ``bound`` × its limit).

    At the event both rows are at their limits with one s̈; an error δb of the event's b moves
    each row's own s̈ by n δb / a, so the row with the larger inertia (per limit) gives it. Where
    the noise of the other row's s̈ set off the event itself, row k's s̈ breaks another row: the
    interval's start s̈ stands in, if it holds."""
    for candidate in (at_bound(point, limit, k, bound, b), 0.5 * knots[DB_START, n - 2]):
        if holds_except(point, limit, candidate, b, row):
            knots[DB_END, n - 2] = 2.0 * candidate
            return


@numba.njit(cache=True)
def _end_segment(context, knots, n, row, sign, slot, s, b, segment_start, point, after):
    """What the event in ``slot`` at (s, b) makes of the branch: (stop or -1 to go on, the row
    and sign that determine s̈ next, the event's kind, the row just left)."""
    table, limit, direction = context.table, context.limit, context.direction
    kind = slot_kind(slot, table.rows, table.dof)
    if kind == SLOT_LIMIT:
        k, bound = slot_row(slot), slot_bound(slot)
        scale = inertia_scale(point)
        m = point[0, k]
        if n >= 2 and knots[KNOT_S, n - 1] == s and abs(m) > ZERO_INERTIA * scale and (
                abs(m) / limit[k] > abs(point[0, row]) / limit[row]):
            _hand_over_slope(point, limit, knots, n, k, bound, b, row)
        zero_length = abs(s - segment_start) <= 1e-12
        if zero_length or abs(m) <= ZERO_INERTIA * scale or bound * m * direction < 0.0:
            return MVC, row, sign, EVENT_ROW, row
        return -1, k, bound, EVENT_ROW, row
    if kind == SLOT_INERTIA:
        # Past a zero of the row's inertia another row may bound s̈ (at a singular point the row
        # is at its limit with s̈ finite; the opposite limit would need s̈ without bound).
        point_at(table, _just_past(s, direction), after)
        row_after, sign_after, _ = determining_row(after, limit, b, direction, 0.0)
        if row_after < 0:
            return MVC, row, sign, EVENT_SIGN, row
        if row_after == row:
            return -1, row, -sign, EVENT_SIGN, row
        return -1, row_after, sign_after, EVENT_SIGN, row
    if kind == SLOT_COULOMB:
        point_at(table, _just_past(s, direction), point)
        row_after, sign_after, _ = determining_row(point, limit, b, direction, 0.0)
        if row_after < 0:
            return MVC, row, sign, EVENT_COULOMB, row
        return -1, row_after, sign_after, EVENT_COULOMB, row
    return (STALL if kind == SLOT_REST else MEET), row, sign, 0, row


@numba.njit(cache=True)
def _start_segment(context, row, sign, kind, left, slot, s, b, point, after, g):
    """A segment's start at the event (s, b) of ``kind`` in ``slot``: (db/ds, dt/ds) there, with
    the event functions into ``g`` (and the table into ``point``). Past a Coulomb kink the
    friction sign and dq/ds are those after it; the row just left by a hand-over is at its limit
    here, and round-off may put it a hair past, from where no crossing would ever be seen: its
    slots start at (or inside) the limit."""
    table, direction = context.table, context.direction
    point_at(table, _just_past(s, direction) if kind == EVENT_COULOMB else s, point)
    slope_b, slope_t = slope(point, context.limit, row, sign, b, direction)
    event_values(point, context.limit, context.coulomb, context.meet, direction, s, b, row, sign, g)
    if kind == EVENT_ROW:
        g[limit_slot(left, 1.0)] = max(g[limit_slot(left, 1.0)], 0.0)
        g[limit_slot(left, -1.0)] = max(g[limit_slot(left, -1.0)], 0.0)
    if kind == EVENT_COULOMB:
        point_at(table, _just_past(s, direction), after)
        g[slot] = after[5, slot_joint(table.rows, slot)]
    return slope_b, slope_t


@numba.njit(cache=True)
def _record_event(events, n_events, kind, s, b, row, sign):
    """The event that ends a segment as row ``n_events`` of ``events``: (kind, s, b, row, sign)."""
    events[n_events, 0], events[n_events, 1], events[n_events, 2] = kind, s, b
    events[n_events, 3], events[n_events, 4] = row, sign
    return n_events + 1


@numba.njit(cache=True, inline="always")
def _result(status, knots, n, events, n_events):
    return (status, knots[KNOT_S, :n].copy(), knots[KNOT_B, :n].copy(), knots[KNOT_T, :n].copy(),
            knots[DB_START, :n - 1].copy(), knots[DB_END, :n - 1].copy(),
            knots[KNOT_ROW, :n - 1].astype(np.int64), knots[KNOT_SIGN, :n - 1].copy(), events[:n_events].copy())


@numba.njit(cache=True, inline="always")
def _buffers(table, start, settings):
    """A branch's work arrays, its first knot written: the table at a step's end, the stages'
    slopes, a half step's stages, two scratch points, the knots, the events, the event functions
    at a step's start, end and inside, which fired, and the slots' crossing directions."""
    rows, dof = table.rows, table.dof
    point = np.zeros((6, rows))  # e (row 4) stays 0 where the steps leave it (no Coulomb friction)
    knots = _new_knots(min(settings.max_knots, KNOT_CAPACITY))
    _set_knot(knots, 0, start.s, start.b, 0.0)
    count = slot_count(rows, dof)
    return (point, np.empty(7), np.empty(7), np.empty(7), np.empty(7), np.empty((6, rows)), np.empty((6, rows)),
            knots, np.empty((settings.max_segments + 2, 5)), np.empty(count), np.empty(count), np.empty(count),
            np.zeros(count, dtype=np.bool_), crossing_directions(rows, dof))


@numba.njit(cache=True, inline="always")
def _branch_start(context, start, settings, point, g):
    """The determining row and sign at the start (row -1 where its s̈ interval is closed), the
    slopes (db/ds, dt/ds) there and the first step; the table there into ``point`` (6, R) and the
    event functions into ``g``."""
    direction = context.direction
    point_at(context.table, start.s, point)
    row, sign, _ = determining_row(point, context.limit, start.b, direction, start.tolerance)
    if row < 0:
        return row, sign, 0.0, 0.0, 0.0
    fb, ft = slope(point, context.limit, row, sign, start.b, direction)
    event_values(point, context.limit, context.coulomb, context.meet, direction, start.s, start.b, row, sign, g)
    h = direction * min(settings.max_step, 1e-3)
    if start.b <= 0.0:
        h = direction * 1e-10  # leaving rest: one tiny step carries the time analytically
    return row, sign, fb, ft, h


def integrate_branch(table: PathTableArrays, limit: np.ndarray, coulomb: np.ndarray, start: BranchStart,
                     meet: MeetCurve, settings: BranchSettings) -> tuple:
    """Integrate one branch from (s, ṡ² = b) until its far end or a stop (:func:`integrate`).

    Parameters
    ----------
    table : PathTableArrays
        The path table.
    limit : np.ndarray
        Shape (R,): the rows' limits.
    coulomb : np.ndarray
        Shape (dof,), bool: the joints with Coulomb friction.
    start : BranchStart
        The start, the direction, the start's tolerance and the far end.
    meet : MeetCurve
        The curve whose meeting stops the branch (empty arrays: none).
    settings : BranchSettings
        Tolerances, the largest step and the bounds on knots and segments.

    Returns
    -------
    tuple
        The stop (a ``StopKind`` code); knots s, b = ṡ², t (K,), in the order integrated; per
        interval (K - 1,): db/ds at its start and end, the determining row (int) and its sign;
        the events (E, 5) at the segments' ends: (``EventKind`` code, s, b, row, sign) each.
    """
    # numba's dispatcher types a plain tuple in C, a NamedTuple in Python (~3 µs each, per branch).
    return _integrate_plain(tuple(table), limit, coulomb, tuple(start), tuple(meet), tuple(settings))


@numba.njit(cache=True)
def _integrate_plain(table, limit, coulomb, start, meet, settings):
    """:func:`integrate` from plain tuples (:func:`integrate_branch`), typed here.

    The once-per-branch kernels (:func:`integrate`, its buffers, start and result) are inlined
    into this one compilation: compiled apart, the engine's cold warm-up took 56 CPU s, not 47."""
    return integrate(PathTableArrays(table[0], table[1], table[2], table[3], table[4], table[5], table[6]), limit,
                     coulomb, BranchStart(start[0], start[1], start[2], start[3], start[4]),
                     MeetCurve(meet[0], meet[1], meet[2], meet[3]),
                     BranchSettings(settings[0], settings[1], settings[2], settings[3], settings[4], settings[5]))


@numba.njit(cache=True, inline="always")
def integrate(table, limit, coulomb, start, meet, settings):
    """:func:`integrate_branch` (its arguments and result) in compiled code.

    Steps are accepted when the Dormand–Prince estimate meets ``settings.rtol``/``atol`` and the
    profile made of the step's knots holds the rows to ``settings.profile_tolerance``
    (:func:`profile_error`). The per-step kernels take the arrays they read, unpacked here; the
    per-event ones the :class:`BranchContext`.
    """
    direction, s_end, friction = start.direction, start.s_end, np.any(coulomb)
    context = BranchContext(table, limit, coulomb, meet, direction, friction)
    rows, dof, breaks = table.rows, table.dof, table.breaks
    point, stage_b, stage_t, half_b, half_t, scratch, after, knots, events, g0, g1, g2, fired, crossing = _buffers(
        table, start, settings)
    row, sign, fb, ft, h = _branch_start(context, start, settings, point, g0)
    n, n_events, status = 1, 0, END
    if row < 0:
        return _result(MVC, knots, n, events, n_events)
    s, b, t = start.s, start.b, 0.0
    segment_start, left, segments = s, -1, 1
    while True:
        h, last = _limited_step(breaks, s, h, direction, s_end)
        if abs(h) < 1e-15:
            status = _underflow_stop(context, knots, n, s, b, row, sign, s_end, scratch)
            break
        here = StepStart(s, b, t, fb, ft)
        b1, t1, eb, et = rk_step(table, limit, direction, friction, row, sign, here, h, point, stage_b, stage_t)
        t1, err = _step_error(here, h, b1, t1, eb, et, settings)
        if not err <= 1.0:
            h *= _error_factor(err)
            continue
        s1 = s_end if last else s + h
        event_values(point, limit, coulomb, meet, direction, s1, b1, row, sign, g1)  # point: the table at s1
        any_fired = False
        for i in range(g0.size):  # which slots cross in their direction
            fired[i] = crossed(g0[i], g1[i], crossing[i])
            any_fired = any_fired or fired[i]
        err_profile, half_tried, b_mid, t_mid = 0.0, np.nan, 0.0, 0.0
        if not any_fired:  # an event cuts the step, and across a Coulomb kink no cubic fits
            b_mid, t_mid = midpoint(b, t, h, stage_b, stage_t)
            err_profile = profile_error(point, limit, b, b1, b_mid, fb, stage_b[6], h, settings.rtol,
                                        settings.profile_tolerance)
            if not err_profile <= 1.0:
                h *= _profile_factor(err_profile)
                continue
            half_tried = (s + 0.5 * (s1 - s)) - s
            row_at(table, s + half_tried, row, scratch)
            offset = half_tried - 0.5 * h
            if offset != 0.0:
                b_mid += offset * 2.0 * at_bound(scratch, limit, row, sign, b_mid)
                t_mid += offset * direction / math.sqrt(max(b_mid, 1e-300))
            half_b[6] = 2.0 * at_bound(scratch, limit, row, sign, b_mid)
        first, sigma, singular_end = -1, 2.0, False
        if any_fired:
            first, sigma = first_crossing(context, row, sign, here, h, fired, g0, g1, point, stage_b, stage_t, g2)
        if first >= 0:
            accepted, b1, t1, s1, first, singular_end, h_retry = _step_to_event(
                context, row, sign, here, h, first, sigma, point, stage_b, stage_t, scratch, half_b, half_t,
                settings)
            if not accepted:
                h = h_retry
                continue
        if s1 != s:
            if n + 1 >= settings.max_knots:
                status = KNOTS
                break
            if n + 1 >= knots.shape[1]:  # room for two more knots
                knots = _grown(knots, n, min(2 * knots.shape[1], settings.max_knots))
            if first >= 0 and slot_kind(first, rows, dof) == SLOT_COULOMB:
                end_slope = _kink_end_slope(table, limit, direction, row, sign, s1, b1, scratch)
            else:
                singular_end = singular_end or abs(point[0, row]) <= ZERO_INERTIA * inertia_scale(point)
                if singular_end:
                    end_slope = 2.0 * (b1 - b) / (s1 - s) - fb
                else:
                    end_slope = 2.0 * at_bound(point, limit, row, sign, b1)
            half_h = (s + 0.5 * (s1 - s)) - s
            if first >= 0 or half_h != half_tried:  # no middle from the profile control
                b_mid, t_mid, _, _ = rk_step(table, limit, direction, friction, row, sign, here, half_h, scratch,
                                             half_b, half_t, False)
            if b <= 0.0:
                t_mid = _time_leaving_rest(t, half_h, b_mid)
            # In the loop, not in helpers (those measured 3-7 % slower: numba counts references to
            # their array arguments): the end's slope, the middle knot with the exact s̈ there (the
            # profile's s̈ error falls like the knot spacing cubed), and the end knot.
            # A step carried onto a zero of the row's inertia has no middle (its s̈ is noise there too).
            carried = singular_end and abs(s1 - s) <= SINGULAR_REACH
            i = n - 1  # the interval from knot n - 1
            if not carried and direction * half_h > 0.0 and direction * (s1 - (s + half_h)) > 0.0:
                knots[DB_START, i], knots[DB_END, i], knots[KNOT_ROW, i], knots[KNOT_SIGN, i] = fb, half_b[6], row, sign
                knots[KNOT_S, n], knots[KNOT_B, n], knots[KNOT_T, n] = s + half_h, b_mid, t_mid
                i, n = n, n + 1
                knots[DB_START, i], knots[DB_END, i], knots[KNOT_ROW, i], knots[KNOT_SIGN, i] = (half_b[6], end_slope,
                                                                                                 row, sign)
            else:  # a step of an ulp or two (up to an event): no double between its ends
                knots[DB_START, i], knots[DB_END, i], knots[KNOT_ROW, i], knots[KNOT_SIGN, i] = fb, end_slope, row, sign
            knots[KNOT_S, n], knots[KNOT_B, n], knots[KNOT_T, n] = s1, b1, t1
            n += 1
        s, b, t = s1, b1, t1
        if first < 0:
            if s == s_end:
                status = END
                break
            fb, ft = stage_b[6], stage_t[6]
            for i in range(g0.size):
                g0[i] = g1[i]
            h = _next_step(h, err, err_profile, direction, settings.max_step)
            continue
        status, row, sign, kind, left = _end_segment(context, knots, n, row, sign, first, s, b, segment_start,
                                                     point, after)
        if status >= 0:
            break
        if segments >= settings.max_segments:
            status = SEGMENTS
            break
        n_events = _record_event(events, n_events, kind, s, b, row, sign)
        segments, segment_start = segments + 1, s
        fb, ft = _start_segment(context, row, sign, kind, left, first, s, b, point, after, g0)
    return _result(status, knots, n, events, n_events)
