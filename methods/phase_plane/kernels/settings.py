"""What the compiled kernels take and share with Python: typed tuples and constants (no numba here).

A :class:`typing.NamedTuple` is a tuple to numba (its fields typed, read by name in nopython
mode), so a kernel takes the path table or a branch's settings as one argument. Passing one from
Python costs about a microsecond more per call than its fields one by one: the kernels called
in Python loops (one float at a time) take the table's arrays unpacked.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from toppbench.methods.phase_plane.rows import ZERO_INERTIA

__all__ = ["ZERO_INERTIA", "BranchContext", "BranchSettings", "BranchStart", "MeetCurve", "PathTableArrays",
           "StepStart", "path_table_arrays", "read_only"]


class PathTableArrays(NamedTuple):
    """The arrays of a :class:`toppbench.methods.phase_plane.PathTable`, as the kernels take them.

    Parameters
    ----------
    breaks : np.ndarray
        Shape (P + 1,): the pieces' ends in s, increasing from 0 to 1.
    mid, half : np.ndarray
        Shape (P,) each: each piece's middle and half-width.
    coef : np.ndarray
        Shape (P, degree + 1, 4 R + dof), C-contiguous: the Chebyshev coefficients of a, b, c, d
        of every row (R columns each), then of dq/ds (dof columns).
    moving_coefficient : np.ndarray
        Shape (R,): the Coulomb coefficient of each row (0 past the torque rows).
    rows, dof : int
        R and the joints.
    """

    breaks: np.ndarray
    mid: np.ndarray
    half: np.ndarray
    coef: np.ndarray
    moving_coefficient: np.ndarray
    rows: int
    dof: int


def path_table_arrays(table) -> PathTableArrays:
    """The arrays of ``table`` (a :class:`toppbench.methods.phase_plane.PathTable`)."""
    return PathTableArrays(table.breakpoints, table.mid, table.half, table.coefficients, table.moving_coefficient,
                           int(table.rows), int(table.dof))


class BranchStart(NamedTuple):
    """Where a branch starts and where it must end (:func:`~.branch.integrate_branch`).

    Parameters
    ----------
    s, b : float
        The start (s, ṡ² = b).
    direction : int
        +1 (forward in s) or -1 (backward).
    tolerance : float
        Relative slack of the s̈ interval at the start (a start on the MVC).
    s_end : float
        The far end: the path's end in ``direction``, or just before a stop of the path, which
        no branch crosses.
    """

    s: float
    b: float
    direction: int
    tolerance: float
    s_end: float


class BranchSettings(NamedTuple):
    """The step control and the bounds of a branch.

    Parameters
    ----------
    rtol, atol : float
        The Dormand–Prince tolerances on b = ṡ² and t.
    max_step : float
        The largest step in s.
    max_knots, max_segments : int
        Bounds on a branch's knots and segments (a stop past either).
    profile_tolerance : float
        The rows' error between knots allowed on the cubic Hermite profile, relative to their
        limits.
    """

    rtol: float
    atol: float
    max_step: float
    max_knots: int
    max_segments: int
    profile_tolerance: float

    @classmethod
    def of(cls, settings) -> BranchSettings:
        """From an object with these fields (:class:`toppbench.methods.phase_plane.integrator.IntegrationSettings`),
        typed as the kernel's one compiled version takes them."""
        return cls(float(settings.rtol), float(settings.atol), float(settings.max_step), int(settings.max_knots),
                   int(settings.max_segments), float(settings.profile_tolerance))


class MeetCurve(NamedTuple):
    """The knot curve a branch stops on meeting (empty arrays: none), increasing in s.

    Parameters
    ----------
    s, b : np.ndarray
        Shape (K,): the knots and b = ṡ² there (K = 0: no curve).
    slope_start, slope_end : np.ndarray
        Shape (K - 1,): db/ds at the start and end of each interval.
    """

    s: np.ndarray
    b: np.ndarray
    slope_start: np.ndarray
    slope_end: np.ndarray


def read_only(values) -> np.ndarray:
    """``values`` as a read-only C-contiguous float array (a view; a copy only where it is not one).

    numba compiles a kernel once per read-only flag and memory order of its arguments: where
    callers mix writable arrays with read-only ones (the table's cached grid blocks), passing every
    argument through this keeps to the one version compiled by the engine's warm-up."""
    out = np.ascontiguousarray(values, dtype=float).view()
    out.setflags(write=False)
    return out


class BranchContext(NamedTuple):
    """What a branch integrates over, the same at every step (built inside the integrator), as
    the per-event kernels take it. The per-step ones take only the arrays they read: numba counts a
    reference to every array of a tuple argument at each call (11 here).

    Parameters
    ----------
    table : PathTableArrays
        The path table.
    limit : np.ndarray
        Shape (R,): the rows' limits.
    coulomb : np.ndarray
        Shape (dof,), bool: the joints with Coulomb friction (their dq/ds = 0 is a kink).
    meet : MeetCurve
        The curve the branch stops on meeting (empty: none).
    direction : int
        +1 (forward in s) or -1 (backward).
    friction : bool
        Whether any joint has Coulomb friction (else a point's dq/ds is not summed).
    """

    table: PathTableArrays
    limit: np.ndarray
    coulomb: np.ndarray
    meet: MeetCurve
    direction: int
    friction: bool


class StepStart(NamedTuple):
    """The state where a step starts, with its slopes there (the step's first stage).

    Parameters
    ----------
    s, b, t : float
        Path position, b = ṡ² and the branch's own time.
    slope_b, slope_t : float
        db/ds = 2 s̈ and dt/ds = ±1/ṡ there.
    """

    s: float
    b: float
    t: float
    slope_b: float
    slope_t: float
