"""The second-order transcriptions shared by the CasADi methods (schemes ``hermite``, ``quadratic``).

On N intervals of s the unknowns are b_k = ṡ_k² and the path acceleration a_k = s̈_k = b'/2 at
the N+1 gridpoints (b_0, b_N are the boundary speeds squared). Every limited quantity is a row
``g = m s̈ + n b + p √b + r`` (torques, then joint accelerations; a joint velocity enters as
``q'² b <= v²``), scaled by its limit.

``"hermite"``
    b is the cubic Hermite interpolant of (b_k, b'_k = 2 a_k) on each interval (s̈ continuous,
    piecewise quadratic): exactly the :class:`SmoothPhaseProfile` the verifier integrates.
    No equality rows. With m, n, r frozen on an interval and no viscous term, g along the
    interval is a cubic; its Bernstein control values are g_k, g_k+1 and the two interior ones
    ``c1 = (−5 g0 + 18 g⅓ − 9 g⅔ + 2 g1)/6``, ``c2 = (2 g0 − 9 g⅓ + 18 g⅔ − 5 g1)/6`` (from the
    rows at fractions 0, ⅓, ⅔, 1), and a cubic lies within the hull of its control values. So
    imposing |g| <= 1 at the gridpoints and on c1, c2 keeps every row within its limit between
    gridpoints too, up to the O(h³) variation of the coefficients inside an interval (and the
    √b curvature of a viscous term). (Hermite–Simpson, rows at the gridpoints and midpoints
    only, is 4th order on arcs but lets the cubic overshoot between the points at a switch:
    measured 7–12 % torque violations on the default suite at every N.)
``"quadratic"``
    b is a C¹ piecewise quadratic (s̈ continuous, piecewise linear): ``b_k+1 = b_k + h (a_k +
    a_k+1)`` as N equality rows; rows at the gridpoints and the quadratic's Bernstein control
    value ``c = 2 g½ − (g0 + g1)/2``. One degree of freedom per interval against two rows per
    interval, so it cannot ride a limit curve exactly: second order but with a large constant
    (UR5 path: gap 2.9e-3 at N = 200 against 4.0e-4 for ``hermite``).

Objective: maximize ∫ b ds of the interpolant (as a minimization of its negative), linear:
``Σ h_k (b_k + b_k+1)/2 + h_k² (a_k − a_k+1)/6``. The time-optimal profile of these problems is
the largest feasible b at every s (the phase-plane picture; exactly so for the first-order
schemes, where it is what toppra computes), which any positive weighting selects. A linear
objective makes the problem without viscous friction a linear program, so every solver
(Ipopt, HiGHS, ...) solves the SAME problem, and Ipopt's Hessian is zero. (Σ h b_k at the
gridpoints alone leaves s̈ undetermined where b is pinned, as on a velocity cap: two solvers
then returned the same b_k with durations 1e-3 apart.) The answer's time is what the
verifier measures on the profile.

The unknowns are ordered stage-wise, x = (a_0, b_1, a_1, ..., b_N−1, a_N−1, a_N), so the
constraint Jacobian is banded. The end speeds are parameters, so no √ is ever taken of a
variable at 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from toppbench.methods.solution import SmoothPhaseProfile
from toppbench.robots.problem import PathProblem

SCHEMES = ("hermite", "quadratic")
FRACTIONS = {"hermite": (1.0 / 3.0, 2.0 / 3.0), "quadratic": (0.5,)}
"""Where inside each interval the rows' coefficients are sampled, per scheme."""

# Coefficient blocks passed per point (a rigid problem has no viscous block).
_BLOCKS_RIGID = ("inertia", "quadratic", "offset")
_BLOCKS_VISCOUS = ("inertia", "quadratic", "viscous", "offset")


@dataclass(frozen=True)
class Rows:
    """Scaled row coefficients at the gridpoints and inside every interval.

    ``knots`` holds the blocks (inertia, quadratic, [viscous,] offset) at the gridpoints, each
    of shape (N+1, rows); ``inner`` the same blocks at the points s_k + f h_k, one tuple per
    fraction f of ``fractions``, each block of shape (N, rows). A row is
    ``inertia s̈ + quadratic b + viscous √b + offset`` in units of its limit.
    """

    s: np.ndarray
    """Gridpoints, shape (N+1,)."""
    knots: tuple[np.ndarray, ...]
    inner: tuple[tuple[np.ndarray, ...], ...]
    fractions: tuple[float, ...]
    lower: np.ndarray
    """Lower bound per row, shape (rows,): −1, or −inf for a velocity row (q'² b >= 0 always)."""
    viscous: bool


def knots(problem: PathProblem, grid: int, end_fraction: float = 0.3, power: float = 2.0) -> np.ndarray:
    """The N+1 gridpoints: uniform, or graded towards an end at rest under viscous friction.

    Near a rest end with viscous friction the optimal b(s) has an s^3/2 term (the friction
    p √b grows like √s), which a piecewise polynomial on a uniform grid resolves only to
    first order in h. Spacing that shrinks towards that end like u^power over the first
    ``end_fraction`` of the intervals (s ~ u³ for power 2) restores second order: measured on
    the viscous pendulum with the ``quadratic`` scheme, gaps 1.2e-3, 8.3e-5, 4.3e-6 at N = 50,
    200, 800 against 1.4e-2, 3.4e-3, 8.8e-4 on the uniform grid. Shape (N+1,).

    Power 1 (s ~ u² near the end) makes √b, and b's s^3/2 term, smooth functions of u, so
    T(N) has the clean expansion c/N² + d/N³ that the reference extrapolation assumes; with
    power 2 (√b ~ u^3/2, first interval ~7/N³) the hermite T(N) of planar_2r-s0-drives at Ipopt
    tol 1e-12 rises again beyond N = 2000 (1.583147, 1.583149, 1.583158 at N = 2000, 4000,
    8000), with power 1 it falls monotonically to within 3e-7 of switching-robust's optimum.
    Power 1 is coarser at the end, though: verified violations 2.5e-4 at N = 500 against
    1.7e-8 for power 2, so the method keeps power 2 by default (option ``rest_grading``).
    """
    u = np.linspace(0.0, 1.0, grid + 1)
    if not problem.robot.has_viscous_friction:
        return u
    density = np.ones_like(u)
    if problem.start_path_speed == 0.0:
        density = np.minimum(density, (u / end_fraction) ** power)
    if problem.end_path_speed == 0.0:
        density = np.minimum(density, ((1.0 - u) / end_fraction) ** power)
    # Cumulative trapezoid of the density: s is C¹ in u.
    s = np.concatenate(([0.0], np.cumsum((density[:-1] + density[1:]) / 2.0)))
    s /= s[-1]
    s[-1] = 1.0
    return s


def scheme_rows(problem: PathProblem, s: np.ndarray, scheme: str) -> Rows:
    """Every row of :meth:`PathProblem.path_constraints` at gridpoints s and inside each interval, scaled."""
    fractions = FRACTIONS[scheme]
    grid = s.size - 1
    h = np.diff(s)
    points = np.concatenate([s] + [s[:-1] + f * h for f in fractions])
    d = problem.path_constraints(points)
    limit = problem.constraint_limit.astype(float).copy()
    inertia, quadratic, viscous = d.inertia.copy(), d.quadratic.copy(), d.viscous.copy()
    offset = d.gravity + d.coulomb
    lower = np.full(limit.size, -1.0)
    if problem.robot.velocity_limit is not None:
        # |q' ṡ| <= v  <=>  q'² b <= v²: linear in b, and never active from below.
        velocity = slice(limit.size - problem.dof, limit.size)
        quadratic[:, velocity] = viscous[:, velocity] ** 2
        viscous[:, velocity] = 0.0
        limit[velocity] = limit[velocity] ** 2
        lower[velocity] = -np.inf
    scale = 1.0 / limit
    has_viscous = bool(np.any(viscous != 0.0))
    blocks = [inertia * scale, quadratic * scale] + ([viscous * scale] if has_viscous else []) + [offset * scale]
    n = grid + 1
    inner = tuple(tuple(b[n + i * grid:n + (i + 1) * grid] for b in blocks) for i in range(len(fractions)))
    return Rows(s, tuple(b[:n] for b in blocks), inner, fractions, lower, has_viscous)


def unknown_count(grid: int) -> int:
    """Length of x: a_0..a_N and b_1..b_N−1."""
    return 2 * grid


def _indices(grid: int) -> tuple[list[int], list[int]]:
    # x = (a_0, b_1, a_1, b_2, ..., b_N−1, a_N−1, a_N): a_k at 2k for k < N, a_N last.
    return list(range(0, 2 * grid - 1, 2)) + [2 * grid - 1], list(range(1, 2 * grid - 1, 2))


def split(x, grid: int):
    """(a, b_inner) from x, as CasADi or numpy slices: a shape (N+1,), b_inner (N−1,)."""
    a_index, b_index = _indices(grid)
    return x[a_index], x[b_index]


def hermite_basis(t: float) -> tuple[tuple[float, float, float, float], tuple[float, float, float, float]]:
    """The cubic Hermite basis (h00, h10, h01, h11) at t in [0, 1] and its derivatives in t."""
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    d00, d10, d01, d11 = 6 * t**2 - 6 * t, 3 * t**2 - 4 * t + 1, -6 * t**2 + 6 * t, 3 * t**2 - 2 * t
    return (h00, h10, h01, h11), (d00, d10, d01, d11)


def hermite_point(b0, b1, a0, a1, h, t: float):
    """b and s̈ = b'/2 at s_k + t h, b the cubic Hermite of (b, b' = 2 s̈) at the interval's ends."""
    (h00, h10, h01, h11), (d00, d10, d01, d11) = hermite_basis(t)
    value = h00 * b0 + 2 * h10 * h * a0 + h01 * b1 + 2 * h11 * h * a1
    accel = (d00 * b0 + 2 * d10 * h * a0 + d01 * b1 + 2 * d11 * h * a1) / (2 * h)
    return value, accel


def build(scheme: str, rows_count: int, grid: int, viscous: bool) -> dict:
    """The symbolic NLP of ``scheme`` for ``casadi.nlpsol`` (keys x, p, f, g; CasADi SX).

    g holds, in this order: for ``quadratic`` the N equality rows; the rows at the gridpoints
    (each point's rows together); the rows at the interior control values (one block per
    control value). Bounds: :func:`constraint_bounds`; parameters: :func:`parameters`.
    """
    import casadi as ca

    x = ca.SX.sym("x", unknown_count(grid))
    a, b_inner = split(x, grid)
    h = ca.SX.sym("h", grid)
    v0, v1 = ca.SX.sym("v0"), ca.SX.sym("v1")
    blocks = _BLOCKS_VISCOUS if viscous else _BLOCKS_RIGID
    fractions = FRACTIONS[scheme]
    at_knots = {name: ca.SX.sym(f"{name}_k", grid + 1, rows_count) for name in blocks}
    inner = [{name: ca.SX.sym(f"{name}_{i}", grid, rows_count) for name in blocks} for i in range(len(fractions))]
    b = ca.vertcat(v0**2, b_inner, v1**2)
    ones = ca.DM.ones(1, rows_count)

    def row(coefficients, accel, speed_sq):
        value = coefficients["inertia"] * (accel @ ones) + coefficients["quadratic"] * (speed_sq @ ones)
        if viscous:
            # b is positive on every profile that moves, but an iterate may not be (inside an
            # interval, or by Ipopt's relaxed bound b_k >= −1e-8): the floor keeps √ finite
            # and never binds at a solution.
            value = value + coefficients["viscous"] * (ca.sqrt(ca.fmax(speed_sq, 1e-12)) @ ones)
        return value + coefficients["offset"]

    g_knots = row(at_knots, a, b)
    parts = []
    if scheme == "quadratic":
        parts.append(b[1:] - b[:-1] - h * (a[:-1] + a[1:]))
        b_mid = b[:-1] + h * (3.0 * a[:-1] + a[1:]) / 4.0
        g_mid = row(inner[0], (a[:-1] + a[1:]) / 2.0, b_mid)
        control = [2.0 * g_mid - (g_knots[:-1, :] + g_knots[1:, :]) / 2.0]
    else:
        g0, g3 = g_knots[:-1, :], g_knots[1:, :]
        g1, g2 = (row(c, point[1], point[0]) for c, point in
                  ((inner[i], hermite_point(b[:-1], b[1:], a[:-1], a[1:], h, f)) for i, f in enumerate(fractions)))
        control = [(-5 * g0 + 18 * g1 - 9 * g2 + 2 * g3) / 6.0, (2 * g0 - 9 * g1 + 18 * g2 - 5 * g3) / 6.0]
    parts.append(ca.reshape(g_knots.T, -1, 1))
    parts += [ca.reshape(c.T, -1, 1) for c in control]
    # −∫ b ds of the cubic Hermite (exact for the quadratic too): h (b_k + b_k+1)/2 + h² (a_k − a_k+1)/6.
    f = -ca.sum1(h * (b[:-1] + b[1:]) / 2.0 + h**2 * (a[:-1] - a[1:]) / 6.0)
    p = ca.vertcat(v0, v1, h, *[ca.reshape(at_knots[n], -1, 1) for n in blocks],
                   *[ca.reshape(c[n], -1, 1) for c in inner for n in blocks])
    return {"x": x, "p": p, "f": f, "g": ca.vertcat(*parts)}


def parameters(rows: Rows, start_speed: float, end_speed: float) -> np.ndarray:
    """The parameter vector of :func:`build` (column-major blocks, as CasADi reshapes)."""
    parts = [np.array([start_speed, end_speed]), np.diff(rows.s)]
    parts += [block.ravel(order="F") for block in rows.knots]
    parts += [block.ravel(order="F") for inner in rows.inner for block in inner]
    return np.concatenate(parts)


def constraint_bounds(scheme: str, rows: Rows) -> tuple[np.ndarray, np.ndarray]:
    """(lbg, ubg) for :func:`build`'s g."""
    grid = rows.s.size - 1
    controls = 1 if scheme == "quadratic" else 2
    equalities = grid if scheme == "quadratic" else 0
    lower = np.concatenate([np.zeros(equalities), np.tile(rows.lower, grid + 1)]
                           + [np.tile(rows.lower, grid)] * controls)
    upper = np.concatenate((np.zeros(equalities), np.ones(rows.lower.size * (grid + 1 + controls * grid))))
    return lower, upper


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


def initial_guess(problem: PathProblem, s: np.ndarray, speeds: np.ndarray | None = None) -> np.ndarray:
    """x from speeds ṡ_k at the gridpoints s (shape (N+1,)), a_k by differences of b."""
    grid = s.size - 1
    if speeds is None:
        speeds = slow_profile(problem, s)
    b = np.asarray(speeds, dtype=float) ** 2
    b[0], b[-1] = problem.start_path_speed**2, problem.end_path_speed**2
    a_index, b_index = _indices(grid)
    x = np.empty(unknown_count(grid))
    x[a_index] = np.gradient(b, s) / 2.0
    x[b_index] = b[1:-1]
    return x


def knot_values(x: np.ndarray, grid: int, start_speed: float, end_speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(ṡ, s̈) at the gridpoints from a solution x, each shape (N+1,)."""
    a, b_inner = split(np.asarray(x, dtype=float).ravel(), grid)
    b = np.concatenate(([start_speed**2], np.maximum(b_inner, 0.0), [end_speed**2]))
    return np.sqrt(b), a


@dataclass(frozen=True)
class Transcription:
    """One problem transcribed on one grid: everything a solver call needs, as numpy arrays.

    ``x0``, ``lbx``, ``ubx`` shape (2N,); ``p`` the parameters of :func:`build`; ``lbg``,
    ``ubg`` the bounds of its g.
    """

    scheme: str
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
    def shape(self) -> tuple[str, int, int, bool]:
        """What the symbolic NLP depends on: (scheme, rows per point, N, viscous)."""
        return self.scheme, self.rows.knots[0].shape[1], self.grid, self.rows.viscous

    def profile(self, x: np.ndarray) -> SmoothPhaseProfile:
        """The answer x as a profile (s̈ continuous; b cubic Hermite, exact for both schemes)."""
        speed, accel = knot_values(x, self.grid, self.start_speed, self.end_speed)
        return SmoothPhaseProfile.from_knots(self.rows.s, speed, accel)


def transcribe(problem: PathProblem, grid: int, scheme: str = "hermite", warm_start=None,
               rest_grading: float = 2.0, start_point: bool = True) -> Transcription:
    """Rows, bounds, parameters and a start point for ``problem`` on N = ``grid`` intervals.

    ``warm_start``: any profile with ``s`` and ``path_velocity`` (interpolated onto the grid);
    default a slow bang-bang guess. ``rest_grading``: the ``power`` of :func:`knots`.
    ``start_point=False`` leaves x0 at zeros (the LP solvers take none; the slow guess costs
    N+1 more dynamics evaluations).
    """
    if scheme not in SCHEMES:
        raise ValueError(f"discretization: unknown scheme {scheme!r} (valid: {', '.join(SCHEMES)})")
    s = knots(problem, grid, power=rest_grading)
    rows = scheme_rows(problem, s, scheme)
    speeds = None if warm_start is None else np.interp(s, warm_start.s, warm_start.path_velocity)
    x0 = initial_guess(problem, s, speeds) if start_point else np.zeros(unknown_count(grid))
    lbx = np.full(x0.size, -np.inf)
    lbx[_indices(grid)[1]] = 0.0
    ubx = np.full(x0.size, np.inf)
    lbg, ubg = constraint_bounds(scheme, rows)
    v0, v1 = problem.start_path_speed, problem.end_path_speed
    return Transcription(scheme, rows, x0, lbx, ubx, parameters(rows, v0, v1), lbg, ubg, v0, v1)
