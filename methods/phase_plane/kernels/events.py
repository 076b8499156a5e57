"""A branch's events and stops: the event functions, their slots and kinds, a crossing's location.

At every knot a branch evaluates one event function per slot (an array g, :func:`event_values`);
an event is a sign change of a slot's g inside a step in the slot's direction
(:func:`crossing_directions`). The slots, for R rows and dof joints:

- ``limit_slot(k, +1)`` = 2k and ``limit_slot(k, -1)`` = 2k + 1: row k reaches its upper or
  lower limit (a hand-over of the determining row, or the MVC);
- ``inertia_slot(R)`` = 2R: the determining row's inertia a changes sign;
- ``coulomb_slot(R, j)`` = 2R + 1 + j: dq_j/ds changes sign (a Coulomb friction kink);
- ``rest_slot(R, dof)``: b = ṡ² reaches 0 (the branch comes to rest);
- ``meet_slot(R, dof)``: the branch meets the other curve (``MeetCurve``) from below;

``slot_count(R, dof)`` slots in all; :func:`slot_kind` tells which of these a slot is.
A segment of a branch ends at an event of kind :class:`EventKind`; a branch ends with a stop
of kind :class:`StopKind`: the kernels hold both as integer codes (the enums' values).
"""

from __future__ import annotations

import enum

import numba
import numpy as np

from toppbench.methods import compilation
from toppbench.methods.phase_plane.kernels.hermite import hermite
from toppbench.methods.phase_plane.kernels.rows import at_bound, inertia_scale, row_value
from toppbench.methods.phase_plane.kernels.runge_kutta import rk_step
from toppbench.methods.phase_plane.kernels.settings import ZERO_INERTIA

compilation.listen()  # before the first kernel compiles: its notice, and compile time kept apart


class StopKind(enum.IntEnum):
    """Why a branch ended (the first value of ``integrate_branch``'s result)."""

    END = 0
    """Reached its far end (the path's end or ``BranchStart.s_end``)."""
    MEET = 1
    """Met the other curve."""
    MVC = 2
    """Reached the maximum-velocity curve (its s̈ interval closed)."""
    STALL = 3
    """Came to rest before its far end."""
    SEGMENTS = 4
    """More segments than ``BranchSettings.max_segments``."""
    KNOTS = 5
    """More knots than ``BranchSettings.max_knots``."""
    UNDERFLOW = 6
    """Its step size underflowed."""


class EventKind(enum.IntEnum):
    """Where a segment of a branch ended (the first column of ``integrate_branch``'s events)."""

    CONSTRAINT = 10
    """Another row reached its limit and determines s̈ from here (a hand-over)."""
    INERTIA_SIGN = 11
    """The determining row's inertia changed sign."""
    COULOMB = 12
    """A joint's dq/ds changed sign (a Coulomb friction kink)."""


# The codes as the kernels compare them (numba freezes module globals: plain ints).
END, MEET, MVC, STALL = int(StopKind.END), int(StopKind.MEET), int(StopKind.MVC), int(StopKind.STALL)
SEGMENTS, KNOTS, UNDERFLOW = int(StopKind.SEGMENTS), int(StopKind.KNOTS), int(StopKind.UNDERFLOW)
EVENT_ROW, EVENT_SIGN, EVENT_COULOMB = (int(EventKind.CONSTRAINT), int(EventKind.INERTIA_SIGN),
                                        int(EventKind.COULOMB))

# What a slot is (:func:`slot_kind`).
SLOT_LIMIT, SLOT_INERTIA, SLOT_COULOMB, SLOT_REST, SLOT_MEET = 0, 1, 2, 3, 4


@numba.njit(cache=True, inline="always")
def limit_slot(row, bound):
    """The slot of row ``row`` reaching its upper (``bound`` > 0) or lower limit."""
    return 2 * row if bound > 0.0 else 2 * row + 1


@numba.njit(cache=True, inline="always")
def slot_row(slot):
    """The row of a limit slot."""
    return slot // 2


@numba.njit(cache=True, inline="always")
def slot_bound(slot):
    """The limit of a limit slot: 1.0 (upper) or -1.0 (lower)."""
    return 1.0 if slot % 2 == 0 else -1.0


@numba.njit(cache=True, inline="always")
def inertia_slot(rows):
    """The slot of the determining row's inertia changing sign."""
    return 2 * rows


@numba.njit(cache=True, inline="always")
def coulomb_slot(rows, joint):
    """The slot of joint ``joint``'s dq/ds changing sign."""
    return 2 * rows + 1 + joint


@numba.njit(cache=True, inline="always")
def slot_joint(rows, slot):
    """The joint of a Coulomb slot."""
    return slot - 2 * rows - 1


@numba.njit(cache=True, inline="always")
def rest_slot(rows, dof):
    """The slot of b = ṡ² reaching 0."""
    return 2 * rows + 1 + dof


@numba.njit(cache=True, inline="always")
def meet_slot(rows, dof):
    """The slot of meeting the other curve."""
    return 2 * rows + 2 + dof


@numba.njit(cache=True, inline="always")
def slot_count(rows, dof):
    """The slots of a branch."""
    return 2 * rows + 3 + dof


@numba.njit(cache=True, inline="always")
def slot_kind(slot, rows, dof):
    """SLOT_LIMIT, SLOT_INERTIA, SLOT_COULOMB, SLOT_REST or SLOT_MEET."""
    if slot < inertia_slot(rows):
        return SLOT_LIMIT
    if slot == inertia_slot(rows):
        return SLOT_INERTIA
    if slot < rest_slot(rows, dof):
        return SLOT_COULOMB
    return SLOT_REST if slot == rest_slot(rows, dof) else SLOT_MEET


@numba.njit(cache=True)
def crossing_directions(rows, dof):
    """Each slot's direction of crossing (slot_count (,) int): -1 from g > 0 to g < 0, +1 the
    other way, 0 either way."""
    out = np.zeros(slot_count(rows, dof), dtype=np.int64)
    for k in range(2 * rows):
        out[k] = -1
    out[rest_slot(rows, dof)] = -1
    out[meet_slot(rows, dof)] = 1  # from below
    return out


@numba.njit(cache=True)
def event_values(point, limit, coulomb, meet, direction, s, b, row, sign, g):
    """The event functions at (s, b) with ``row`` held at ``sign`` × its limit, into ``g``
    (slot_count,), from the table there in ``point`` (6, R); ``limit`` (R,), ``coulomb`` (dof,)
    bool, ``meet`` a MeetCurve. It runs at every step: it takes the arrays it reads, no more."""
    rows, dof = limit.size, coulomb.size
    sdd = at_bound(point, limit, row, sign, b)
    scale = inertia_scale(point)
    for k in range(rows):
        if k == row or 0.0 < abs(point[0, k]) <= ZERO_INERTIA * max(scale, 1e-300):
            # A row whose inertia passes through zero here bounds no s̈: its crossing is judged
            # next to that zero, not on it. Rows without inertia (velocity caps) count everywhere.
            g[limit_slot(k, 1.0)] = 1.0
            g[limit_slot(k, -1.0)] = 1.0
            continue
        value = row_value(point, k, sdd, b)
        g[limit_slot(k, 1.0)] = limit[k] - value
        g[limit_slot(k, -1.0)] = limit[k] + value
    g[inertia_slot(rows)] = point[0, row]
    for j in range(dof):
        g[coulomb_slot(rows, j)] = point[5, j] if coulomb[j] else 1.0
    g[rest_slot(rows, dof)] = b
    # A step may overshoot the meet curve's far end: compare with its end value so the crossing is seen.
    meet_gap = -1.0
    if meet.s.size >= 2 and meet.s[0] <= s <= meet.s[-1]:
        meet_gap = b - hermite(meet.s, meet.b, meet.slope_start, meet.slope_end, s)
    elif meet.s.size >= 2 and direction > 0 and s > meet.s[-1]:
        meet_gap = b - meet.b[-1]
    elif meet.s.size >= 2 and direction < 0 and s < meet.s[0]:
        meet_gap = b - meet.b[0]
    g[meet_slot(rows, dof)] = meet_gap


@numba.njit(cache=True, inline="always")
def crossed(g_start, g_end, crossing):
    """Whether a slot's g crosses in its direction (``crossing``, see :func:`crossing_directions`)
    from ``g_start`` to ``g_end`` over a step."""
    both_zero = g_start == 0.0 and g_end == 0.0
    up = g_start <= 0.0 and g_end >= 0.0 and not both_zero
    down = g_start >= 0.0 and g_end <= 0.0 and not both_zero
    return (up and crossing > 0) or (down and crossing < 0) or ((up or down) and crossing == 0)


@numba.njit(cache=True)
def first_crossing(context, row, sign, start, h, fired, g_start, g_end, point, stage_b, stage_t, g):
    """The slot that crosses first in a step of size h from ``start`` and where: (slot, σ), the
    crossing at s + σ h (σ in [0, 1]; slot -1 if none fired). ``point``, ``stage_b``, ``stage_t``
    and ``g`` are scratch (overwritten)."""
    first, first_sigma = -1, 2.0
    for i in range(fired.size):
        if fired[i]:
            sigma = locate_crossing(context, row, sign, start, h, i, g_start[i], g_end[i], point, stage_b, stage_t, g)
            if sigma < first_sigma:
                first, first_sigma = i, sigma
    return first, first_sigma


@numba.njit(cache=True)
def locate_crossing(context, row, sign, start, h, slot, g_lo, g_hi, point, stage_b, stage_t, g):
    """σ in [0, 1] where slot ``slot`` crosses in the step of size h from ``start``, g at σ = 0
    and σ = 1 being ``g_lo`` and ``g_hi``: Illinois regula falsi, each value from a fresh step
    of size σh, then bisection after 100 iterations (where g is flat on one side of the root and
    steep on the other, e.g. a branch 2e-10 under a braking arc it runs along, Illinois creeps
    along the flat side and would take the event where g has not crossed yet).

    A row at its limit where the step starts (the row a hand-over just left) and past it at the
    step's end may have gone inside first and crossed later (the rows' bounds cross twice in the
    step): a value inside nearer the start, searched down to 2⁻⁴⁰ of the step, brackets that
    later crossing; without one it crossed at once (σ = 0)."""
    table, limit, coulomb, meet, direction, friction = (context.table, context.limit, context.coulomb, context.meet,
                                                        context.direction, context.friction)
    lo, hi = 0.0, 1.0
    if g_lo == 0.0 and g_hi != 0.0 and slot < inertia_slot(limit.size):
        for k in range(1, 41):
            sigma = 0.5**k
            b_step, _, _, _ = rk_step(table, limit, direction, friction, row, sign, start, sigma * h, point, stage_b,
                                      stage_t)
            event_values(point, limit, coulomb, meet, direction, start.s + sigma * h, b_step, row, sign, g)
            value = g[slot]
            if value != 0.0 and (value > 0.0) != (g_hi > 0.0):
                lo, g_lo = sigma, value
                break
            if value != 0.0:
                hi, g_hi = sigma, value
    sigma = 0.0 if g_lo == 0.0 else hi
    if g_lo == 0.0 or g_hi == 0.0:
        return sigma
    side = 0
    for iteration in range(300):
        sigma = (lo * g_hi - hi * g_lo) / (g_hi - g_lo) if iteration < 100 else 0.5 * (lo + hi)
        if not (lo < sigma < hi):
            sigma = 0.5 * (lo + hi)
        b_step, _, _, _ = rk_step(table, limit, direction, friction, row, sign, start, sigma * h, point, stage_b,
                                  stage_t)
        event_values(point, limit, coulomb, meet, direction, start.s + sigma * h, b_step, row, sign, g)
        value = g[slot]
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
        if (hi - lo) * abs(h) <= 4e-16 * max(1.0, abs(start.s)) or iteration == 299:
            sigma = hi
            break
    return sigma
