"""Stops of the path (dq/ds = 0 on every joint) and their switching points."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from toppbench.methods.phase_plane.mvc import maximum_velocity_curve
from toppbench.methods.phase_plane.rows import RowCoefficients
from toppbench.methods.phase_plane.switching_points import PointKind, SwitchingPoint
from toppbench.methods.phase_plane.table import PathTable

STOP_TOLERANCE = 1e-9  # |dq/ds| relative to its largest value on the path, below which a joint is at rest


def path_stops(table: PathTable, path) -> np.ndarray:
    """The s where the path stops, dq/ds = 0 on every joint at once (its ends included).

    Every joint's dq/ds is a polynomial on each piece of the table (a spline's is quadratic, its
    Chebyshev interpolant exact to round-off): its real roots on the piece are the candidates,
    kept where every joint's dq/ds of the exact ``path`` vanishes there too (to
    ``STOP_TOLERANCE`` of the largest |dq/ds|). A root next to a piece boundary is that
    boundary (the knot of a repeated waypoint). Shape (m,), increasing.
    """
    tangent_column = 4 * table.rows
    tangent = table.coefficients[:, :, tangent_column:tangent_column + table.dof]  # (pieces, degree + 1, dof)
    # |Σ c_k T_k| <= Σ |c_k| bounds every joint's |dq/ds| on a piece; its largest is the scale.
    scale = float(np.max(np.abs(tangent).sum(axis=1))) if tangent.size else 0.0
    if scale == 0.0:
        return np.zeros(0)
    tolerance = STOP_TOLERANCE * scale
    # |c_0| − Σ_k>0 |c_k| bounds a joint's |dq/ds| from below on a piece (|T_k| <= 1): a piece where
    # some joint stays above twice the tolerance holds no point at rest (the interpolant is exact
    # to round-off far below the tolerance), and where every piece has one there is no stop.
    floor = np.abs(tangent[:, 0, :]) - np.abs(tangent[:, 1:, :]).sum(axis=1)  # (pieces, dof)
    if np.all(np.max(floor, axis=1) > 2.0 * tolerance):
        return np.zeros(0)
    series = tangent.transpose(0, 2, 1).reshape(-1, tangent.shape[1])  # (pieces × dof, degree + 1)
    piece = np.repeat(np.arange(tangent.shape[0]), table.dof)
    significant = np.abs(series) > 1e-3 * tolerance
    degree = int(np.max(np.nonzero(significant.any(axis=0))[0], initial=0))
    moving = significant[:, 1:].any(axis=1)  # a joint at rest on a whole piece stops nowhere in particular
    if degree <= 2:
        # c0 + c1 T1 + c2 T2 = (c0 - c2) + c1 x + 2 c2 x²: both roots at once.
        c0, c1, c2 = (series[:, k] if k < series.shape[1] else np.zeros(len(series)) for k in range(3))
        constant, linear, quadratic = c0 - c2, c1, 2.0 * c2
        discriminant = linear**2 - 4.0 * quadratic * constant
        flat = np.abs(quadratic) <= 1e-3 * tolerance
        with np.errstate(divide="ignore", invalid="ignore"):
            # Numerically stable roots; a double root (dq/ds touching 0) may come out slightly complex.
            root_d = np.sqrt(np.maximum(discriminant, 0.0))
            big = -0.5 * (linear + np.where(linear >= 0.0, root_d, -root_d))
            first = np.where(flat, -constant / linear, big / quadratic)
            second = np.where(flat, np.nan, constant / big)
        real = flat | (discriminant >= -1e-12 * scale**2)
        roots = np.where((moving & real)[:, None], np.stack((first, second), axis=1), np.nan)
        owners = np.repeat(piece[:, None], 2, axis=1)
        keep = np.isfinite(roots) & (np.abs(roots) <= 1.0 + 1e-9)
        x, owner = roots[keep], owners[keep]
    else:
        found = [(k, r.real) for k in np.flatnonzero(moving)
                 for r in np.polynomial.chebyshev.chebroots(
                     np.polynomial.chebyshev.chebtrim(series[k], 1e-3 * tolerance))
                 if abs(r.imag) <= 1e-6 and abs(r.real) <= 1.0 + 1e-9]
        owner = np.array([piece[k] for k, _ in found], dtype=int)
        x = np.array([r for _, r in found])
    if x.size == 0:
        return np.zeros(0)
    candidates = np.sort(table.mid[owner] + table.half[owner] * np.clip(x, -1.0, 1.0))
    # A root next to a piece boundary is that boundary.
    nearest = table.breakpoints[np.argmin(np.abs(table.breakpoints[None, :] - candidates[:, None]), axis=1)]
    candidates = np.unique(np.where(np.abs(nearest - candidates) <= 1e-9, nearest, candidates))
    at_rest = np.max(np.abs(path.dq_ds(candidates)), axis=1) <= tolerance
    stops: list[float] = []
    for s_c in candidates[at_rest]:
        if not stops or s_c - stops[-1] > 1e-9:
            stops.append(float(s_c))
    return np.array(stops)


def sampled_path_stops(path, samples: int = 4001) -> np.ndarray:
    """:func:`path_stops` for a path without a table: the roots of every joint's dq/ds between
    ``samples`` uniform samples (by root finding) and the samples where it vanishes, kept where
    every joint is at rest (to ``STOP_TOLERANCE`` of the largest |dq/ds|). Shape (m,), increasing."""
    s = np.linspace(0.0, 1.0, samples)
    tangent = path.dq_ds(s)
    tolerance = STOP_TOLERANCE * float(np.max(np.abs(tangent)))
    candidates = list(s[np.max(np.abs(tangent), axis=1) <= tolerance])
    for j in range(tangent.shape[1]):
        for k in np.flatnonzero(tangent[:-1, j] * tangent[1:, j] < 0.0):
            candidates.append(brentq(lambda x, j=j: float(path.dq_ds(np.array([x]))[0, j]), s[k], s[k + 1], xtol=1e-15))
    if not candidates:
        return np.zeros(0)
    stops = np.unique(candidates)
    at_rest = np.max(np.abs(path.dq_ds(stops)), axis=1) <= tolerance
    return stops[at_rest]


def _one_sided_columns(table: PathTable, s: float, side: float) -> tuple[np.ndarray, np.ndarray]:
    """The table's columns (a, b, c, d of every row, then dq/ds) at s as the limit from ``side``
    (−1: from below, +1: from above), and their s-derivatives: at a knot the path's d²q/ds²
    jumps, so each side has its own. Shapes (4 R + dof,) each."""
    breaks = table.breakpoints
    piece = int(np.searchsorted(breaks, s, side="left" if side < 0 else "right")) - 1
    piece = min(max(piece, 0), table.mid.size - 1)
    x = min(max((s - table.mid[piece]) / table.half[piece], -1.0), 1.0)
    series = table.coefficients[piece]
    values = np.polynomial.chebyshev.chebval(x, series)
    slopes = np.polynomial.chebyshev.chebval(x, np.polynomial.chebyshev.chebder(series, axis=0)) / table.half[piece]
    return values, slopes


class InadmissibleStop(ValueError):
    """No path speed is admissible where the path stops: no motion passes there."""

    def __init__(self, s: float, detail: str) -> None:
        super().__init__(f"at the stop s={s:.9g} {detail}")
        self.s = s
        self.detail = detail


def _speed_rows(values: np.ndarray, limit: np.ndarray, moving: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the path stops (every a_j = 0) row j reads |b_j ṡ² + c_j ṡ + d_j + e_j| <= limit_j:
    the two conditions g(ṡ) = constant + linear ṡ + quadratic ṡ² >= 0 of every row, as arrays
    (constant, linear, quadratic), each shape (2 R,) (upper sides first)."""
    rows = limit.size
    speed_squared, speed = values[rows:2 * rows], values[2 * rows:3 * rows]
    offset = values[3 * rows:4 * rows] + moving
    return (np.concatenate((limit - offset, limit + offset)), np.concatenate((-speed, speed)),
            np.concatenate((-speed_squared, speed_squared)))


def _roots(constant: np.ndarray, linear: np.ndarray, quadratic: np.ndarray) -> np.ndarray:
    """Every real root of the quadratics (numerically stable form), shape (2 M,), NaN where none."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        discriminant = linear**2 - 4.0 * quadratic * constant
        big = -0.5 * (linear + np.where(linear >= 0.0, 1.0, -1.0) * np.sqrt(discriminant))
        first = np.where(quadratic != 0.0, big / quadratic, np.where(linear != 0.0, -constant / linear, np.nan))
        second = np.where((quadratic != 0.0) & (big != 0.0), constant / big, np.nan)
    return np.where(np.isfinite(np.concatenate((first, second))), np.concatenate((first, second)), np.nan)


def speed_band(constant: np.ndarray, linear: np.ndarray, quadratic: np.ndarray) -> tuple[float, float]:
    """The lowest band [floor, top] of ṡ >= 0 where every g(ṡ) = constant + linear ṡ +
    quadratic ṡ² >= 0 (arrays of shape (M,)); (NaN, NaN) where no ṡ is admissible. Compiled: the
    compiled MVC's own band (:func:`~toppbench.methods.phase_plane.kernels.mvc.lowest_band`)."""
    from toppbench.methods.phase_plane.kernels.mvc import lowest_band

    quadratics = np.ascontiguousarray(np.stack((constant, linear, quadratic), axis=1), dtype=float)
    floor, top = lowest_band(quadratics, quadratics.shape[0])
    return (float(floor), float(top)) if not math.isnan(floor) else (math.nan, math.nan)


def _closures_above(constant: np.ndarray, linear: np.ndarray, quadratic: np.ndarray, floor: float) -> np.ndarray:
    """Each g's least root at or above ``floor`` past which it turns negative (inf if none), shape (M,)."""
    roots = _roots(constant, linear, quadratic).reshape(2, -1)
    with np.errstate(invalid="ignore", over="ignore"):
        past = roots * (1.0 + 1e-9) + 1e-300
        closing = (roots >= floor * (1.0 - 1e-12)) & (constant + linear * past + quadratic * past * past < 0.0)
    return np.min(np.where(closing, roots, np.inf), axis=0)


def stop_point(table: PathTable, limit: np.ndarray, s_star: float, step: float) -> SwitchingPoint | None:
    """The switching point where the path stops (dq/ds = 0 on every joint at s*).

    There every inertia term m_j vanishes at once, so each row bounds ṡ alone: ṡ* is the largest
    ṡ with every |b_j ṡ² + c_j ṡ + d_j + e_j| <= limit_j (the MVC at s*, from the one-sided
    rows of both sides where d²q/ds² jumps). A braking curve reaches (s*, ṡ*) from below s* and an
    accelerating one leaves it above, each along the limiting slope of the row that bounds ṡ*
    on its side (:meth:`MvcAnalysis.singular_point`'s formula, Pham 2014); their starts are
    ``step`` away. None if no limit bounds ṡ at s*.

    Where rest is inadmissible at s* (gravity beyond a limit, which b_j ṡ² can offset: the
    admissible speeds have a floor there, as the compiled MVC sees them) ṡ* is the top of the
    lowest band of admissible speeds (:func:`speed_band`). Raises :class:`InadmissibleStop`
    where no speed is admissible at s*.
    """
    rows = limit.size
    sides = {}
    moving_signs: dict[float, np.ndarray] = {}
    for side in (-1.0, 1.0):
        values, slopes = _one_sided_columns(table, s_star, side)
        block = lambda k, v=values: v[k * rows:(k + 1) * rows]  # noqa: E731
        moving = table.moving_coefficient.copy()
        # The friction sign of the motion on this side: dq_j/ds ≈ side × (s − s*) × d²q_j/ds².
        curvature = slopes[4 * rows: 4 * rows + table.dof]
        moving[: table.dof] *= np.sign(side * curvature)
        moving_signs[side] = moving
        # Each row's own velocity-only bound: one row per sample, with a = 0.
        alone = RowCoefficients(np.full(rows, s_star), np.zeros((rows, 1)), block(1)[:, None], block(2)[:, None],
                                block(3)[:, None], moving[:, None])
        bounds = maximum_velocity_curve(alone, limit[:, None])
        sides[side] = (values, slopes, bounds)
    sd_star = float(min(np.min(sides[-1.0][2]), np.min(sides[1.0][2])))
    if sd_star == 0.0:  # rest inadmissible: ṡ* is the top of the band above the floor
        speed_rows = {side: _speed_rows(values, limit, moving_signs[side])
                      for side, (values, _, _) in sides.items()}
        floor, top = speed_band(*(np.concatenate([speed_rows[side][k] for side in sides]) for k in range(3)))
        if math.isnan(floor):
            raise InadmissibleStop(s_star, "the path stops here (dq/ds = 0) and no path speed is admissible, nor rest")
        sd_star = top
        for side, (values, slopes, _) in sides.items():
            # Each row's own bound on this side: its first closure above the floor.
            closures = _closures_above(*speed_rows[side], floor).reshape(2, rows)
            sides[side] = (values, slopes, np.min(closures, axis=0))
    if not math.isfinite(sd_star) or sd_star <= 0.0:
        return None
    starts = {}
    for side, (values, slopes, bounds) in sides.items():
        j = int(np.argmin(bounds))
        accel = 0.0
        if bounds[j] <= sd_star * (1.0 + 1e-12):  # on this side's own singular curve
            d = lambda k, v=slopes, j=j: v[k * rows + j]  # noqa: E731
            numerator = d(1) * sd_star**2 + d(2) * sd_star + d(3)
            denominator = d(0) + 2.0 * values[rows + j] + values[2 * rows + j] / sd_star
            accel = -numerator / denominator if denominator != 0.0 else 0.0
        b = sd_star**2 + side * 2.0 * accel * step
        starts[side] = (s_star + side * step, math.sqrt(max(b, 0.0)))
    return SwitchingPoint(s_star, sd_star, PointKind.STOP, backward_start=starts[-1.0], forward_start=starts[1.0])

