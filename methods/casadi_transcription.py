"""The second-order transcription shared by the CasADi methods (scheme ``"quadratic"``).

On N uniform intervals of s (step h) the squared path speed b = ṡ² is a C¹ piecewise
quadratic: the unknowns are b_k and the path acceleration a_k = s̈ = b'/2 at the N+1
gridpoints, tied by

    b_k+1 = b_k + h (a_k + a_k+1)                       (trapezoid rule on b' = 2 s̈, exact)

so s̈ is continuous and piecewise linear, and on interval k, with x = s − s_k,

    b(x) = b_k + 2 a_k x + (a_k+1 − a_k) x² / h.

Every limited quantity is a row ``g = m s̈ + n b + p √b + r`` (torques, then joint
accelerations; joint velocities enter as ``q'² b <= v²``), scaled by its limit. Without
viscous friction (p = 0) and with m, n, r frozen on an interval, g(x) is a quadratic in x;
its Bernstein form on the interval has the control values g_k, g_k+1 and
``c_k = 2 g(s_k+½) − (g_k + g_k+1) / 2``, and a quadratic lies within the hull of its control
values. So the rows are imposed at the gridpoints (g_k) and at the interval control points
(c_k): |g| <= 1 between gridpoints, up to the O(h³) variation of m, n, r within an interval
(and the √b curvature of a viscous term). The midpoint value itself is implied
(g_k+½ = (g_k + 2 c_k + g_k+1) / 4).

The objective is Σ 2h / (√b_k + √b_k+1), convex in b (the exact time of a linear b; the
answer's true time, of the quadratic b, is what the verifier measures). Without viscous
friction every row is linear in (b, a): a convex program with linear constraints. The end
speeds are parameters, so no √ is ever taken of a variable at 0.

The unknowns are ordered stage-wise, x = (a_0, b_1, a_1, ..., b_N−1, a_N−1, a_N), the
equality rows in the same order, so the KKT system is banded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toppbench.methods.solution import SmoothPhaseProfile
from toppbench.robots.problem import PathProblem

# Row kinds of the parameter layout: coefficient blocks passed per point.
_BLOCKS_RIGID = ("inertia", "quadratic", "offset")
_BLOCKS_VISCOUS = ("inertia", "quadratic", "viscous", "offset")


@dataclass(frozen=True)
class Rows:
    """Scaled row coefficients at the gridpoints and interval midpoints.

    Each array has shape (N+1, rows) (``*_knots``) or (N, rows) (``*_mid``); a row is
    ``inertia s̈ + quadratic b + viscous √b + offset`` in units of its limit.
    """

    s: np.ndarray
    """Gridpoints, shape (N+1,)."""
    knots: tuple[np.ndarray, ...]
    mid: tuple[np.ndarray, ...]
    lower: np.ndarray
    """Lower bound per row, shape (rows,): −1, or −inf for a velocity row (q'² b >= 0 always)."""
    viscous: bool


def knots(problem: PathProblem, grid: int, end_fraction: float = 0.3, power: float = 2.0) -> np.ndarray:
    """The N+1 gridpoints: uniform, or graded towards an end at rest under viscous friction.

    Near a rest end with viscous friction the optimal b(s) has an s^3/2 term (the friction
    p √b grows like √s), which a piecewise quadratic on a uniform grid resolves only to
    first order in h. Spacing that shrinks towards that end like u^power over the first
    ``end_fraction`` of the intervals (s ~ u³ for power 2) restores second order: measured on
    the viscous pendulum, gaps 1.2e-3, 8.3e-5, 4.3e-6 at N = 50, 200, 800 against 1.4e-2,
    3.4e-3, 8.8e-4 on the uniform grid. Shape (N+1,).
    """
    u = np.linspace(0.0, 1.0, grid + 1)
    if not problem.robot.has_viscous_friction:
        return u
    density = np.ones_like(u)
    if problem.start_path_speed == 0.0:
        density = np.minimum(density, (u / end_fraction) ** power)
    if problem.end_path_speed == 0.0:
        density = np.minimum(density, ((1.0 - u) / end_fraction) ** power)
    # Cumulative trapezoid of the (piecewise linear) density: s is C¹ in u.
    s = np.concatenate(([0.0], np.cumsum((density[:-1] + density[1:]) / 2.0)))
    s /= s[-1]
    s[-1] = 1.0
    return s


def quadratic_rows(problem: PathProblem, s: np.ndarray) -> Rows:
    """Every row of :meth:`PathProblem.path_constraints` at gridpoints s and midpoints, scaled."""
    grid = s.size - 1
    points = np.concatenate((s, (s[:-1] + s[1:]) / 2.0))
    d = problem.path_constraints(points)
    limit = problem.constraint_limit.astype(float).copy()
    inertia, quadratic, viscous = d.inertia.copy(), d.quadratic.copy(), d.viscous.copy()
    offset = d.gravity + d.coulomb
    lower = np.full(limit.size, -1.0)
    robot = problem.robot
    if robot.velocity_limit is not None:
        # |q' ṡ| <= v  <=>  q'² b <= v²: linear in b, and never active from below.
        velocity = slice(limit.size - problem.dof, limit.size)
        quadratic[:, velocity] = viscous[:, velocity] ** 2
        viscous[:, velocity] = 0.0
        limit[velocity] = limit[velocity] ** 2
        lower[velocity] = -np.inf
    scale = 1.0 / limit
    blocks = [inertia * scale, quadratic * scale]
    has_viscous = bool(np.any(viscous != 0.0))
    if has_viscous:
        blocks.append(viscous * scale)
    blocks.append(offset * scale)
    n = grid + 1
    return Rows(s, tuple(b[:n] for b in blocks), tuple(b[n:] for b in blocks), lower, has_viscous)


def unknown_count(grid: int) -> int:
    """Length of x: a_0..a_N and b_1..b_N−1."""
    return 2 * grid


def split(x, grid: int):
    """(a, b_inner) from x, as CasADi or numpy slices: a shape (N+1,), b_inner (N−1,)."""
    # x = (a_0, b_1, a_1, b_2, ..., b_N−1, a_N−1, a_N): a_k at 2k for k < N, a_N last.
    a_index = list(range(0, 2 * grid - 1, 2)) + [2 * grid - 1]
    b_index = list(range(1, 2 * grid - 1, 2))
    return x[a_index], x[b_index]


def build(rows_count: int, grid: int, viscous: bool):
    """The symbolic NLP of the quadratic scheme.

    Returns
    -------
    dict
        ``x``, ``p``, ``f``, ``g`` (CasADi SX) for ``casadi.nlpsol``; g holds the N
        equalities, then the rows at the gridpoints, then at the control points (each point's
        rows together). Bounds: :func:`constraint_bounds`.
    """
    import casadi as ca

    x = ca.SX.sym("x", unknown_count(grid))
    a, b_inner = split(x, grid)
    h = ca.SX.sym("h", grid)
    v0, v1 = ca.SX.sym("v0"), ca.SX.sym("v1")
    blocks = _BLOCKS_VISCOUS if viscous else _BLOCKS_RIGID
    knots = {name: ca.SX.sym(f"{name}_k", grid + 1, rows_count) for name in blocks}
    mid = {name: ca.SX.sym(f"{name}_m", grid, rows_count) for name in blocks}
    b = ca.vertcat(v0**2, b_inner, v1**2)
    root = ca.vertcat(v0, ca.sqrt(b_inner), v1)
    equalities = b[1:] - b[:-1] - h * (a[:-1] + a[1:])
    a_mid = (a[:-1] + a[1:]) / 2.0
    b_mid = b[:-1] + h * (3.0 * a[:-1] + a[1:]) / 4.0
    ones = ca.DM.ones(1, rows_count)

    def row(coefficients, accel, speed_sq, speed):
        value = coefficients["inertia"] * (accel @ ones) + coefficients["quadratic"] * (speed_sq @ ones)
        if viscous:
            value = value + coefficients["viscous"] * (speed @ ones)
        return value + coefficients["offset"]

    # √b at the midpoint only with viscous friction; b_mid > 0 there on every profile that
    # moves, but an iterate may not, hence the floor (it never binds at a solution).
    g_knots = row(knots, a, b, root)
    g_mid = row(mid, a_mid, b_mid, ca.sqrt(ca.fmax(b_mid, 1e-12)) if viscous else None)
    control = 2.0 * g_mid - (g_knots[:-1, :] + g_knots[1:, :]) / 2.0
    g = ca.vertcat(equalities, ca.reshape(g_knots.T, -1, 1), ca.reshape(control.T, -1, 1))
    f = ca.sum1(2.0 * h / (root[:-1] + root[1:]))
    p = ca.vertcat(v0, v1, h, *[ca.reshape(knots[n], -1, 1) for n in blocks], *[ca.reshape(mid[n], -1, 1) for n in blocks])
    return {"x": x, "p": p, "f": f, "g": g}


def parameters(rows: Rows, start_speed: float, end_speed: float) -> np.ndarray:
    """The parameter vector of :func:`build` (column-major blocks, as CasADi reshapes)."""
    parts = [np.array([start_speed, end_speed]), np.diff(rows.s)]
    parts += [block.ravel(order="F") for block in rows.knots]
    parts += [block.ravel(order="F") for block in rows.mid]
    return np.concatenate(parts)


def constraint_bounds(rows: Rows, grid: int) -> tuple[np.ndarray, np.ndarray]:
    """(lbg, ubg) for :func:`build`'s g: equalities, then knot rows, then control rows."""
    per_point = rows.lower
    lower = np.concatenate((np.zeros(grid), np.tile(per_point, grid + 1), np.tile(per_point, grid)))
    upper = np.concatenate((np.zeros(grid), np.ones(rows.lower.size * (2 * grid + 1))))
    return lower, upper


def initial_guess(problem: PathProblem, s: np.ndarray, speeds: np.ndarray | None = None) -> np.ndarray:
    """x from speeds ṡ_k at the gridpoints s (shape (N+1,)), a_k by differences of b."""
    grid = s.size - 1
    if speeds is None:
        speeds = slow_profile(problem, s)
    b = np.asarray(speeds, dtype=float) ** 2
    b[0], b[-1] = problem.start_path_speed**2, problem.end_path_speed**2
    accel = np.gradient(b, s) / 2.0
    x = np.empty(unknown_count(grid))
    x[list(range(0, 2 * grid - 1, 2)) + [2 * grid - 1]] = accel
    x[list(range(1, 2 * grid - 1, 2))] = b[1:-1]
    return x


def slow_profile(problem: PathProblem, s: np.ndarray) -> np.ndarray:
    """A slow bang-bang guess: half the smallest rest-to-rest acceleration the limits allow."""
    dynamics = problem.path_dynamics(s)
    spare = problem.torque_limit - np.abs(dynamics.gravity + dynamics.coulomb)
    with np.errstate(divide="ignore"):
        ratio = np.where(np.abs(dynamics.inertia) > 0.0, spare / np.abs(dynamics.inertia), np.inf)
    accel = max(float(np.min(ratio)) * 0.5, 1e-6)
    v0, v1 = problem.start_path_speed, problem.end_path_speed
    up = np.sqrt(v0**2 + 2 * accel * s)
    down = np.sqrt(v1**2 + 2 * accel * (1.0 - s))
    return np.maximum(np.minimum(up, down), 1e-3)


def knot_values(x: np.ndarray, grid: int, start_speed: float, end_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(ṡ, s̈) at the gridpoints from a solution x, each shape (N+1,)."""
    x = np.asarray(x, dtype=float).ravel()
    a, b_inner = split(x, grid)
    b = np.concatenate(([start_speed**2], np.maximum(b_inner, 0.0), [end_speed**2]))
    return np.sqrt(b), a



@dataclass(frozen=True)
class Transcription:
    """One problem transcribed on one grid: everything a solver call needs, as numpy arrays.

    ``x0`` (2N,), ``lbx``/``ubx`` (2N,), ``p`` (parameters of :func:`build`), ``lbg``/``ubg``
    (bounds of its g).
    """

    rows: Rows
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    p: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    start_speed: float
    end_speed: float

    @property
    def grid(self) -> int:
        return self.rows.s.size - 1

    @property
    def shape(self) -> tuple[int, int, bool]:
        """What the symbolic NLP depends on: (rows per point, N, viscous)."""
        return self.rows.knots[0].shape[1], self.grid, self.rows.viscous

    def profile(self, x: np.ndarray) -> SmoothPhaseProfile:
        """The answer x as a profile (b quadratic, s̈ continuous: Hermite-exact)."""
        speed, accel = knot_values(x, self.grid, self.start_speed, self.end_speed)
        return SmoothPhaseProfile.from_knots(self.rows.s, speed, accel)


def transcribe(problem: PathProblem, grid: int, warm_start=None, s: np.ndarray | None = None) -> Transcription:
    """Rows, bounds, parameters and a start point for ``problem`` on N = ``grid`` intervals.

    ``warm_start``: any profile with ``s`` and ``path_velocity`` (interpolated onto the grid);
    default a slow bang-bang guess. ``s``: the gridpoints (default :func:`knots`).
    """
    s = knots(problem, grid) if s is None else np.asarray(s, dtype=float)
    rows = quadratic_rows(problem, s)
    speeds = None if warm_start is None else np.interp(s, warm_start.s, warm_start.path_velocity)
    x0 = initial_guess(problem, s, speeds)
    lbx = np.full(x0.size, -np.inf)
    _, b_index = split(np.arange(x0.size), grid)
    lbx[b_index] = 0.0
    ubx = np.full(x0.size, np.inf)
    lbg, ubg = constraint_bounds(rows, grid)
    v0, v1 = problem.start_path_speed, problem.end_path_speed
    return Transcription(rows, x0, lbx, ubx, parameters(rows, v0, v1), lbg, ubg, v0, v1)
