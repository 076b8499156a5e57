"""Presolve: can any parameterization exist? Infeasible only where the phase plane says so.

Gravity above a torque limit at rest does NOT make a path infeasible: wherever m_j(s) ≠ 0 a
path acceleration s̈ can balance it. A path is infeasible (as checked here, on a grid of s plus
every point where some inertia term m_j(s) crosses zero) when

* the start is at rest and no s̈ >= 0 is admissible there (the motion could not leave rest), or
  the start speed ṡ_0 > 0 admits no s̈ at all (it is above the maximum-velocity curve);
* the end is at rest and no s̈ <= 0 is admissible there (the motion could not arrive at rest),
  or the end speed admits no s̈;
* at some s no path speed ṡ > 0 admits an s̈ (the admissible ṡ at that s are at most {0}).

"Admissible" means within every row of :meth:`toppbench.robots.problem.PathProblem.path_constraints`:
joint torques with viscous and Coulomb friction (at rest, Coulomb friction in the direction of the
motion that is about to start or has just ended), joint accelerations and joint velocities.
The check is conservative: it never calls a feasible path infeasible except within round-off,
and a path it passes can still be infeasible between its samples or globally (a start speed
too high to brake in time); the methods find those. Where a joint reverses (dq_j/ds = 0) its
Coulomb friction is set-valued, and a point there counts as closed only if it is closed with
the friction of either side (toppra and casadi, which take one side, may still find it closed).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from toppbench.methods.phase_plane.rows import ZERO_INERTIA, RowCoefficients, acceleration_bounds
from toppbench.methods.phase_plane.table import PathTable
from toppbench.methods.solution import Solution, Status
from toppbench.robots.problem import PathDynamics, PathProblem, path_torque

SAMPLES = 2001
"""Path positions checked (uniform in s), besides the zero crossings of every m_j(s)."""

CRAWL_SPEED = 1e-6
"""A path speed tried first at every point: where it is admissible the point is passable."""

RELATIVE_TOLERANCE = 1e-9
"""An interval closed by less than this (relative to the size of its bounds) counts as open."""


class Obstruction(str, enum.Enum):
    """Where a path problem is infeasible."""

    START = "start"
    END = "end"
    PATH = "path"


@dataclass(frozen=True)
class TorqueShortfall:
    """Where a path problem is infeasible, the least torque (a force, for a prismatic joint) one
    joint needs there against its limit: the rows in conflict said in physical terms.

    ``needed`` is a lower bound over every motion still open at that point: at rest the least
    |τ_j| over the path accelerations s̈ the other limits (and leaving or arriving at rest) allow;
    on the path the least |τ_j| over every path speed ṡ > 0 and the s̈ the other limits allow
    there (any s̈ where the joint's inertia term vanishes and τ_j does not depend on it).
    """

    joint: str
    needed: float
    limit: float
    unit: str
    """'N·m' (revolute joint) or 'N' (prismatic)."""
    gravity: float
    """The joint's gravity torque there."""
    friction: float
    """Its Coulomb friction there, in the direction of the motion (0 if none)."""
    path_velocity: float = 0.0
    """ṡ where ``needed`` holds (0: at rest, or the limit ṡ → 0+)."""
    path_acceleration: float = 0.0
    """s̈ of the least torque (0: holding still against gravity and friction)."""
    within: tuple[str, ...] = ()
    """Other rows whose limits bound that s̈."""

    def describe(self, s: float) -> str:
        """One clause, e.g. 'shoulder needs ≥ 6.2 N·m to hold against gravity (6.2 N·m) at s = 1, limit 2 N·m'."""
        unit = self.unit
        terms = [(name, f"{abs(value):.3g} {unit}") for name, value in
                 (("gravity", self.gravity), ("Coulomb friction", self.friction)) if value != 0.0]
        text = f"{self.joint} needs ≥ {self.needed:.3g} {unit}"
        holding = self.path_velocity == 0.0 and self.path_acceleration == 0.0
        if terms and holding:
            # At rest gravity is held; Coulomb friction must be overcome to start or stop moving.
            verbs = {"gravity": "hold against", "Coulomb friction": "overcome"}
            text += " to " + " and ".join(f"{verbs[name]} {name} ({value})" for name, value in terms)
        text += f" at s = {s:.6g}"
        if self.path_velocity > 0.0:
            text += f", ṡ = {self.path_velocity:.3g}"
        if self.path_acceleration != 0.0:
            text += f" with s̈ = {self.path_acceleration:.3g}"
            if self.within:
                text += f", the bound of {', '.join(self.within)}"
        if terms and not holding:
            text += " (" + ", ".join(f"{name} {value}" for name, value in terms) + ")"
        return text + f", limit {self.limit:.3g} {unit}"

    def as_record(self) -> dict:
        return {"joint": self.joint, "needed": self.needed, "limit": self.limit, "unit": self.unit,
                "path_velocity": self.path_velocity}


@dataclass(frozen=True)
class Feasibility:
    """The presolve's verdict: feasible, or where (``obstruction``, ``s``) and by which limits."""

    feasible: bool
    obstruction: Obstruction | None = None
    s: float = float("nan")
    limits: tuple[str, ...] = ()
    """Names of the constraint rows in conflict there (``PathProblem.constraint_names``)."""
    detail: str = ""
    shortfall: TorqueShortfall | None = None
    """The torque a joint lacks there, where a torque row is in conflict and it can be said."""

    def reason(self) -> str:
        """One line: which obstruction, where, and which limits."""
        if self.feasible:
            return ""
        obstruction = self.obstruction  # every infeasible answer names one
        where = f"at the {obstruction.value}" if obstruction in (Obstruction.START, Obstruction.END) else "on the path"
        return f"infeasible {where} at s={self.s:.6g}: {self.detail}"

    def as_record(self) -> dict:
        """JSON-ready fields for the ``check`` command and method details."""
        return {
            "feasible": self.feasible,
            "obstruction": None if self.obstruction is None else self.obstruction.value,
            "s": None if self.feasible else self.s,
            "limits": list(self.limits),
            "torque_needed": None if self.shortfall is None else self.shortfall.as_record(),
            "message": self.reason(),
        }


@dataclass(frozen=True)
class PointDynamics:
    """Path dynamics at one s, named as in :class:`PathDynamics`; every array has shape (n,)."""

    s: float
    inertia: np.ndarray
    quadratic: np.ndarray
    viscous: np.ndarray
    gravity: np.ndarray
    coulomb: np.ndarray

    def acceleration_bounds(self, limit: np.ndarray, path_velocity: float) -> tuple[float, float, int, int]:
        """The engine's admissible s̈ interval at (s, ṡ): (lower, upper, row of lower, row of upper)."""
        rows = RowCoefficients(self.s, self.inertia, self.quadratic, self.viscous, self.gravity, self.coulomb)
        return acceleration_bounds(rows, limit, path_velocity)


def _zero_small_inertia(d: PathDynamics) -> PathDynamics:
    """Rows whose m_j is round-off next to the largest |m| on the whole path bound ṡ, not s̈."""
    scale = float(np.max(np.abs(d.inertia))) if d.inertia.size else 0.0
    tiny = np.abs(d.inertia) <= ZERO_INERTIA * max(scale, 1e-300)
    return replace(d, inertia=np.where(tiny, 0.0, d.inertia))


def _friction_variants(problem: PathProblem, d: PathDynamics) -> tuple[PathDynamics, ...]:
    """``d``, plus, where a joint's dq/ds is zero to round-off (it reverses there and its Coulomb
    friction is set-valued in [-F_c, F_c]), ``d`` with that friction at +F_c and at -F_c."""
    friction = problem.robot.coulomb_friction
    if not np.any(friction > 0.0):  # no Coulomb friction: no variant, and no tangent to evaluate
        return (d,)
    tangent = np.abs(problem.path.dq_ds(d.s))
    reversing = (tangent <= ZERO_INERTIA * max(float(np.max(tangent)), 1e-300)) & (friction > 0.0)
    if not np.any(reversing):
        return (d,)
    n = problem.dof
    variants = [d]
    for sign in (1.0, -1.0):
        coulomb = d.coulomb.copy()
        coulomb[:, :n] = np.where(reversing, sign * friction, coulomb[:, :n])
        variants.append(replace(d, coulomb=coulomb))
    return tuple(variants)


def _point(d: PathDynamics, i: int) -> PointDynamics:
    return PointDynamics(float(d.s[i]), d.inertia[i], d.quadratic[i], d.viscous[i], d.gravity[i], d.coulomb[i])


def _at_rest(point: PointDynamics) -> PointDynamics:
    """The one-sided limit ṡ → 0+: Coulomb friction already acts (the motion starts or ends forward)."""
    return replace(point, gravity=point.gravity + point.coulomb, coulomb=np.zeros_like(point.coulomb))


def _margins(point: PointDynamics | PathDynamics, limit: np.ndarray,
             speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """At each ṡ of ``speeds`` (shape (C,)): (max lower − min upper, its lower row, its upper row).

    ``point`` is one point (arrays (rows,), every speed tried there) or C points (arrays
    (C, rows), one speed each).

    A zero-inertia row j bounds ṡ alone; outside its limit it closes the interval by its excess
    (reported as both rows). Non-finite torques (ṡ² overflowing) close it too. Shapes (C,).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        rest = path_torque(point, 0.0, speeds[:, None])  # (C, rows): n ṡ² + p ṡ + r (+ c)
        m = point.inertia
        active = m != 0.0
        safe = np.where(active, m, 1.0)
        a = (limit - rest) / safe
        b = (-limit - rest) / safe
        lower = np.where(active, np.minimum(a, b), -np.inf)
        upper = np.where(active, np.maximum(a, b), np.inf)
        low_row, high_row = np.argmax(lower, axis=1), np.argmin(upper, axis=1)
        low, high = np.max(lower, axis=1), np.min(upper, axis=1)
        size = np.maximum(np.maximum(np.abs(low), np.abs(high)), 1e-300)  # relative: s̈ has no natural unit
        gap = np.where(np.isfinite(low) & np.isfinite(high), (low - high) / size, -np.inf)
        # Zero-inertia rows: relative excess over the limit.
        excess = np.where(active, -np.inf, (np.abs(rest) - limit) / limit)
        worst_zero = np.argmax(excess, axis=1)
        zero_gap = np.max(excess, axis=1)
        use_zero = zero_gap > gap
        gap = np.where(use_zero, zero_gap, gap)
        low_row = np.where(use_zero, worst_zero, low_row)
        high_row = np.where(use_zero, worst_zero, high_row)
        broken = ~np.all(np.isfinite(rest), axis=1)
    return np.where(broken, np.inf, gap), low_row, high_row  # inf: the torques overflow


def _crawl_gaps(d: PathDynamics, limit: np.ndarray, speeds: np.ndarray, table: PathTable | None) -> np.ndarray:
    """:func:`_margins`'s gap at N points, one speed each (N,); compiled where the engine's
    ``table`` is in use (its kernels are loaded), else in NumPy."""
    if table is None:
        return _margins(d, limit, speeds)[0]
    from toppbench.methods.phase_plane.kernels.mvc import crawl_gaps
    from toppbench.methods.phase_plane.kernels.settings import read_only

    arrays = (read_only(a) for a in (d.inertia, d.quadratic, d.viscous, d.gravity, d.coulomb, limit, speeds))
    return crawl_gaps(*arrays)


def _positive_roots(c0: np.ndarray, c1: np.ndarray, c2: np.ndarray) -> np.ndarray:
    """Every real root ṡ > 0 of c0 + c1 ṡ + c2 ṡ² (arrays of one shape), flattened."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        discriminant = c1**2 - 4.0 * c0 * c2
        root = np.sqrt(np.where(discriminant >= 0.0, discriminant, np.nan))
        quadratic = c2 != 0.0
        roots = np.concatenate((
            np.where(quadratic, (-c1 + root) / (2.0 * c2), np.nan),
            np.where(quadratic, (-c1 - root) / (2.0 * c2), np.nan),
            np.where(~quadratic & (c1 != 0.0), -c0 / c1, np.nan),
        ))
    return roots[np.isfinite(roots) & (roots > 0.0)]


def _closed_for_every_speed(point: PointDynamics, limit: np.ndarray) -> tuple[bool, int, int]:
    """Whether no ṡ > 0 admits an s̈ at this point; else False. With the rows in conflict.

    Every limit pair (upper of row j − lower of row k) and every zero-inertia row is a
    quadratic in ṡ; the admissible ṡ are where all are >= 0, a union of intervals whose ends are
    among their roots. So it is enough to try every root, a point between each two, one below
    the smallest and one above the largest.
    """
    m = point.inertia
    active = np.flatnonzero(m != 0.0)
    zero = np.flatnonzero(m == 0.0)
    offset = point.gravity + point.coulomb
    sign = np.sign(m)
    coefficients = []
    for j in active:
        for k in active:
            if j != k:
                coefficients.append((
                    (sign[j] * limit[j] - offset[j]) / m[j] - (-sign[k] * limit[k] - offset[k]) / m[k],
                    -point.viscous[j] / m[j] + point.viscous[k] / m[k],
                    -point.quadratic[j] / m[j] + point.quadratic[k] / m[k],
                ))
    for k in zero:
        for side in (1.0, -1.0):
            coefficients.append((limit[k] - side * offset[k], -side * point.viscous[k], -side * point.quadratic[k]))
    roots = (np.unique(_positive_roots(*(np.array(c, dtype=float) for c in zip(*coefficients)))) if coefficients
             else np.array([]))
    if roots.size:
        candidates = np.concatenate((roots, (roots[:-1] + roots[1:]) / 2.0, [roots[0] / 2.0, 2.0 * roots[-1]]))
    else:
        candidates = np.array([1.0])
    gap, low_row, high_row = _margins(point, limit, candidates)
    best = int(np.argmin(gap))
    return bool(gap[best] > RELATIVE_TOLERANCE), int(low_row[best]), int(high_row[best])


def _inertia_zero_crossings(constraints: Callable[[np.ndarray], PathDynamics], d: PathDynamics,
                            iterations: int = 50, table: PathTable | None = None) -> tuple[PathDynamics, ...]:
    """Every (s, row) where m_row(s) changes sign between samples, refined by bisection, with m_row = 0.

    Returned twice, with Coulomb friction as just before and as just after the crossing: where a
    joint reverses there its friction is set-valued, and either sign may be the one that fits.
    Empty if no m_row changes sign. With the engine's ``table`` (which ``constraints`` reads)
    the bisection runs compiled on it, to the same brackets.
    """
    i, j = np.nonzero(d.inertia[:-1] * d.inertia[1:] < 0.0)
    if i.size == 0:
        return ()
    rows = np.arange(i.size)
    low, high = d.s[i].copy(), d.s[i + 1].copy()
    sign_low = np.sign(d.inertia[i, j])
    if table is not None:
        low, high = table.inertia_sign_bisection(low, high, j, sign_low > 0.0, iterations)
    else:
        for _ in range(iterations):
            mid = (low + high) / 2.0
            same = np.sign(constraints(mid).inertia[rows, j]) == sign_low
            low, high = np.where(same, mid, low), np.where(same, high, mid)
    # One call for the crossings and both sides of them (each sample is evaluated on its own).
    count = low.size
    both = constraints(np.concatenate(((low + high) / 2.0, low, high)))
    crossing = PathDynamics(both.s[:count], *(getattr(both, name)[:count] for name in _COEFFICIENTS))
    inertia = crossing.inertia.copy()
    inertia[rows, j] = 0.0
    return tuple(replace(crossing, inertia=inertia, coulomb=both.coulomb[side * count:(side + 1) * count])
                 for side in (1, 2))


_COEFFICIENTS = ("inertia", "quadratic", "viscous", "gravity", "coulomb")
"""The (N, rows) arrays of a :class:`PathDynamics`, in its order."""


def _names(problem: PathProblem, rows: tuple[int, ...]) -> tuple[str, ...]:
    names = problem.constraint_names
    return tuple(dict.fromkeys(names[r] for r in rows))


def _force_unit(problem: PathProblem, joint: int) -> str:
    """The unit of joint ``joint``'s torque row: N for a prismatic joint, N·m for a revolute one."""
    return "N" if problem.robot.model.joints[joint + 1].shortname().startswith("JointModelP") else "N·m"


def _others_window(rest_point: PointDynamics, limit: np.ndarray, skip: int) -> tuple[float, float, int, int]:
    """The s̈ interval every row but ``skip`` with inertia allows at rest (``rest_point`` as
    :func:`_at_rest` makes it): (lower, upper, row of lower, row of upper), rows -1 where unbounded."""
    rest, m = path_torque(rest_point, 0.0, 0.0), rest_point.inertia
    active = (m != 0.0) & (np.arange(m.size) != skip)
    if not np.any(active):
        return -np.inf, np.inf, -1, -1
    safe = np.where(active, m, 1.0)
    a, b = (limit - rest) / safe, (-limit - rest) / safe
    lower = np.where(active, np.minimum(a, b), -np.inf)
    upper = np.where(active, np.maximum(a, b), np.inf)
    low_row, high_row = int(np.argmax(lower)), int(np.argmin(upper))
    return float(lower[low_row]), float(upper[high_row]), low_row, high_row


def _least_torque_at_rest(problem: PathProblem, point: PointDynamics, friction: float, joint: int,
                          low: float, high: float, rows: tuple[int, int]) -> TorqueShortfall | None:
    """The least |τ_joint| at rest over s̈ in [low, high] (bounded by ``rows``, -1: by no row), if
    above the joint's limit; ``point`` as :func:`_at_rest` makes it (gravity and Coulomb friction
    summed), ``friction`` the Coulomb part."""
    limit = problem.constraint_limit
    if not low <= high:
        return None  # the other rows alone leave no s̈: no torque would do
    m, rest = float(point.inertia[joint]), float(path_torque(point, 0.0, 0.0)[joint])
    if m == 0.0:
        sdd = 0.0
    else:
        sdd = min(max(-rest / m, low), high)  # nearest to the s̈ where the torque would be zero
    needed = abs(m * sdd + rest)
    if not needed > limit[joint] * (1.0 + RELATIVE_TOLERANCE):
        return None
    names = problem.constraint_names
    within = tuple(dict.fromkeys(names[row] for bound, row in zip((low, high), rows) if row >= 0 and sdd == bound))
    return TorqueShortfall(names[joint], needed, float(limit[joint]), _force_unit(problem, joint),
                           float(point.gravity[joint]) - friction, friction, 0.0, float(sdd), within)


def _rest_shortfall(problem: PathProblem, point: PointDynamics, where: Obstruction,
                    rows: tuple[int, ...]) -> TorqueShortfall | None:
    """At a start or end at rest: the least torque a torque row in ``rows`` needs with every other
    limit held and s̈ >= 0 (leaving rest) or s̈ <= 0 (arriving); None if none lacks one."""
    rest, limit = _at_rest(point), problem.constraint_limit
    found = []
    for joint in sorted({r for r in rows if r < problem.dof}):
        low, high, low_row, high_row = _others_window(rest, limit, joint)
        if where is Obstruction.START and low < 0.0:
            low, low_row = 0.0, -1
        if where is Obstruction.END and high > 0.0:
            high, high_row = 0.0, -1
        shortfall = _least_torque_at_rest(problem, rest, float(point.coulomb[joint]), joint, low, high,
                                          (low_row, high_row))
        if shortfall is not None:
            found.append(shortfall)
    return max(found, key=lambda f: f.needed / f.limit) if found else None


def _least_passing_torque(problem: PathProblem, point: PointDynamics, joint: int) -> TorqueShortfall | None:
    """The least |τ_joint| over every path speed ṡ > 0 and every s̈ the other rows allow there, if
    above the joint's limit (None otherwise, or where the other rows alone leave no motion).

    With R(ṡ) = n ṡ² + p ṡ + r + c, each other row k with inertia bounds s̈ by a quadratic in ṡ
    (its lower and upper bounds l_k, u_k), and τ_joint = m (s̈ − s̈₀) with s̈₀ = −R_joint/m. The least
    |τ_joint| is |m| max(0, max_k (l_k − s̈₀), max_k (s̈₀ − u_k)): a maximum of quadratics, least at
    ṡ → 0+, at a root or vertex of one or where two cross (between those it is one monotone
    quadratic, and past the last it cannot fall). Those speeds are tried where the other rows
    hold together (l_k <= u_k', zero-inertia rows within their limits)."""
    limit, m = problem.constraint_limit, point.inertia
    coefficients = np.stack([point.gravity + point.coulomb, point.viscous, point.quadratic], axis=1)  # R, (rows, 3)
    others = [k for k in range(m.size) if k != joint]
    active = [k for k in others if m[k] != 0.0]
    zero = [k for k in others if m[k] == 0.0]
    if m[joint] == 0.0:
        return None
    lower = {k: -(np.sign(m[k]) * limit[k] * np.array([1.0, 0.0, 0.0]) + coefficients[k]) / m[k] for k in active}
    upper = {k: (np.sign(m[k]) * limit[k] * np.array([1.0, 0.0, 0.0]) - coefficients[k]) / m[k] for k in active}
    zero_torque = -coefficients[joint] / m[joint]
    pieces = [lower[k] - zero_torque for k in active] + [zero_torque - upper[k] for k in active]
    if not pieces:
        return None
    # Differences that bound the speeds where the other rows hold together.
    holding = [upper[k] - lower[q] for k in active for q in active]
    holding += [side * limit[k] * np.array([1.0, 0.0, 0.0]) - side * coefficients[k]
                for k in zero for side in (1.0, -1.0)]
    quadratics = pieces + [a - b for i, a in enumerate(pieces) for b in pieces[i + 1:]] + holding
    c = np.array(quadratics)
    speeds = [np.array([0.0]), _positive_roots(c[:, 0], c[:, 1], c[:, 2])]
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = -c[:, 1] / (2.0 * c[:, 2])
    speeds.append(vertex[np.isfinite(vertex) & (vertex > 0.0)])
    x = np.unique(np.concatenate(speeds))
    powers = np.stack([np.ones_like(x), x, x * x])  # (3, X)
    held = np.all(np.array(holding) @ powers >= 0.0, axis=0) if holding else np.ones(x.size, dtype=bool)
    if not np.any(held):
        return None
    gap = np.maximum(0.0, np.max(np.array(pieces) @ powers, axis=0))
    best = int(np.argmin(np.where(held, gap, np.inf)))
    needed = abs(m[joint]) * float(gap[best])
    if not needed > limit[joint] * (1.0 + RELATIVE_TOLERANCE):
        return None
    speed = float(x[best])
    low = max((float(lower[k] @ powers[:, best]), k) for k in active)
    high = min((float(upper[k] @ powers[:, best]), k) for k in active)
    s0 = float(zero_torque @ powers[:, best])
    bound, row = low if s0 < low[0] else high
    names = problem.constraint_names
    return TorqueShortfall(names[joint], needed, float(limit[joint]), _force_unit(problem, joint),
                           float(point.gravity[joint]), float(point.coulomb[joint]), speed, bound, (names[row],))


def _passing_shortfall(problem: PathProblem, points: list[PointDynamics],
                       conflicts: list[tuple[int, int]]) -> TorqueShortfall | None:
    """At a path point no ṡ > 0 can pass, in every friction variant (``points``, with the rows in
    conflict of :func:`_closed_for_every_speed` in ``conflicts``): the least torque the torque row
    in conflict needs, the smallest over the variants (the friction there is set-valued)."""
    limit, found = problem.constraint_limit, []
    for point, (low_row, high_row) in zip(points, conflicts):
        joints = {r for r in (low_row, high_row) if r < problem.dof}
        if not joints:
            return None  # a kinematic row in conflict in this variant: no torque says it
        shortfalls = []
        for joint in sorted(joints):
            if low_row == high_row and point.inertia[joint] == 0.0:
                # τ = n ṡ² + p ṡ + (r + c), whatever s̈: its least |τ| over ṡ > 0 (none if it has a root there).
                n, p, c0 = float(point.quadratic[joint]), float(point.viscous[joint]), float(point.gravity[joint]
                                                                                           + point.coulomb[joint])
                if _positive_roots(np.array([c0]), np.array([p]), np.array([n])).size:
                    continue
                vertex = -p / (2.0 * n) if n != 0.0 else 0.0
                at = vertex if vertex > 0.0 and abs(n * vertex**2 + p * vertex + c0) < abs(c0) else 0.0
                needed = abs(n * at**2 + p * at + c0)
                if needed > limit[joint] * (1.0 + RELATIVE_TOLERANCE):
                    shortfalls.append(TorqueShortfall(problem.constraint_names[joint], needed, float(limit[joint]),
                                                      _force_unit(problem, joint), float(point.gravity[joint]),
                                                      float(point.coulomb[joint]), at))
                continue
            shortfall = _least_passing_torque(problem, point, joint)
            if shortfall is not None:
                shortfalls.append(shortfall)
        if not shortfalls:
            return None
        found.append(max(shortfalls, key=lambda f: f.needed / f.limit))
    return min(found, key=lambda f: f.needed / f.limit) if found else None


def _with_shortfall(detail: str, shortfall: TorqueShortfall | None, s: float) -> str:
    return detail if shortfall is None else f"{shortfall.describe(s)}; {detail}"


def _boundary(problem: PathProblem, point: PointDynamics, speed: float, where: Obstruction) -> Feasibility | None:
    """The start or end state: admissible, or the reason it is not."""
    limit = problem.constraint_limit
    s = point.s
    if speed > 0.0:
        gap, low_row, high_row = _margins(point, limit, np.array([speed]))
        if gap[0] <= RELATIVE_TOLERANCE:
            return None
        if gap[0] == np.inf:
            return Feasibility(False, where, s, (), f"the {where.value} path speed {speed:g} makes the path "
                               "dynamics overflow (ṡ² is not a finite number)")
        rows = _names(problem, (int(low_row[0]), int(high_row[0])))
        return Feasibility(False, where, s, rows, f"the {where.value} path speed {speed:g} admits no path "
                           f"acceleration (above the maximum-velocity curve; limits in conflict: {', '.join(rows)})")
    rest = _at_rest(point)
    gap, low_row, high_row = _margins(rest, limit, np.array([0.0]))
    if gap[0] > RELATIVE_TOLERANCE:
        conflict = (int(low_row[0]), int(high_row[0]))
        rows = _names(problem, conflict)
        shortfall = _rest_shortfall(problem, point, where, conflict)
        return Feasibility(False, where, s, rows, _with_shortfall(
            f"at rest no path acceleration satisfies every limit (limits in conflict: {', '.join(rows)})",
            shortfall, s),
            shortfall)
    # Leaving rest needs s̈ >= 0, arriving at rest s̈ <= 0: the side the interval must reach.
    lower, upper, lower_joint, upper_joint = rest.acceleration_bounds(limit, 0.0)
    size = max(abs(lower), abs(upper), 1e-300) if np.isfinite(lower) and np.isfinite(upper) else 1.0
    if where is Obstruction.START and upper < -RELATIVE_TOLERANCE * size:
        rows = _names(problem, (upper_joint,))
        shortfall = _rest_shortfall(problem, point, where, (upper_joint,))
        return Feasibility(False, where, s, rows, "cannot leave rest: " + _with_shortfall(
            f"{rows[0]} allows only s̈ <= {upper:.6g} < 0", shortfall, s), shortfall)
    if where is Obstruction.END and lower > RELATIVE_TOLERANCE * size:
        rows = _names(problem, (lower_joint,))
        shortfall = _rest_shortfall(problem, point, where, (lower_joint,))
        return Feasibility(False, where, s, rows, "cannot arrive at rest: " + _with_shortfall(
            f"{rows[0]} needs s̈ >= {lower:.6g} > 0", shortfall, s), shortfall)
    return None


def _boundary_admissible(point: PointDynamics, limit: np.ndarray, speed: float, where: Obstruction) -> bool:
    """Whether :func:`_boundary` finds this start or end state admissible (returns None), by the
    engine's compiled kernels in the same arithmetic (:func:`toppbench.methods.phase_plane.kernels.mvc.crawl_gaps`
    is :func:`_margins`'s gap, :func:`toppbench.methods.phase_plane.kernels.rows.point_bounds` the s̈ interval of
    :func:`toppbench.methods.phase_plane.acceleration_bounds`): the common case without NumPy's
    per-call overhead. False sends the state to :func:`_boundary` for the reason."""
    from toppbench.methods.phase_plane.kernels.mvc import crawl_gaps
    from toppbench.methods.phase_plane.kernels.rows import point_bounds
    from toppbench.methods.phase_plane.kernels.settings import read_only

    if speed > 0.0:
        arrays = (point.inertia, point.quadratic, point.viscous, point.gravity, point.coulomb)
    else:  # at rest: the one-sided limit of _at_rest, Coulomb friction already acting
        arrays = (point.inertia, point.quadratic, point.viscous, point.gravity + point.coulomb,
                  np.zeros_like(point.coulomb))
    rows = [read_only(np.reshape(a, (1, -1))) for a in arrays]
    gap = crawl_gaps(*rows, read_only(limit), read_only([float(speed)]))[0]
    if speed > 0.0 or gap > RELATIVE_TOLERANCE:
        return bool(gap <= RELATIVE_TOLERANCE)
    table_point = np.zeros((6, limit.size))  # a, b, c, d, e rows as the engine's table holds them
    table_point[:5] = np.concatenate(rows)
    lower, upper, _, _ = point_bounds(table_point, limit, 0.0)
    size = max(abs(lower), abs(upper), 1e-300) if np.isfinite(lower) and np.isfinite(upper) else 1.0
    if where is Obstruction.START:
        return not upper < -RELATIVE_TOLERANCE * size
    return not lower > RELATIVE_TOLERANCE * size


def check_feasibility(problem: PathProblem, samples: int = SAMPLES,
                      constraints: Callable[[np.ndarray], PathDynamics] | None = None,
                      table: PathTable | None = None) -> Feasibility:
    """Whether a parameterization can exist; if not, where and which limits (see the module doc).

    Parameters
    ----------
    problem
        The path problem (every row of ``path_constraints``, with its boundary speeds).
    samples
        Uniform path positions checked for a point no ṡ > 0 can pass.
    constraints
        The rows at samples s (N,), as ``problem.path_constraints`` (the default, exact) gives
        them; a method that already holds them in a table (the compiled engine's
        :meth:`toppbench.methods.phase_plane.table.PathTable.path_constraints`) passes it instead of
        a second batch of Pinocchio calls.
    table
        The compiled engine's table, instead of ``constraints``: its rows, and the compiled
        refinement of the zero crossings of m_j on it.
    """
    limit = problem.constraint_limit
    constraints = table.path_constraints if table is not None else (constraints or problem.path_constraints)
    d = _zero_small_inertia(constraints(np.linspace(0.0, 1.0, samples)))
    for point, speed, where in ((_point(d, 0), problem.start_path_speed, Obstruction.START),
                                (_point(d, d.s.size - 1), problem.end_path_speed, Obstruction.END)):
        # With the engine's table its kernels (loaded already) screen the state; NumPy gives the reason.
        if table is not None and _boundary_admissible(point, limit, speed, where):
            continue
        verdict = _boundary(problem, point, speed, where)
        if verdict is not None:
            return verdict
    suspects = []
    # Each group: the same points in variants that differ in Coulomb friction only (a joint that
    # reverses there); a point counts as closed only if it is closed in every variant.
    for variants in (_friction_variants(problem, d), _inertia_zero_crossings(constraints, d, table=table)):
        if not variants:
            continue
        # One admissible crawl speed proves a point passable; only the others need a closer look.
        crawl = np.full(variants[0].s.size, CRAWL_SPEED)
        closed = np.logical_and.reduce([_crawl_gaps(v, limit, crawl, table) > RELATIVE_TOLERANCE for v in variants])
        suspects += [(float(variants[0].s[i]), variants, int(i)) for i in np.flatnonzero(closed)]
    for s, variants, i in sorted(suspects, key=lambda item: item[0]):
        points = [_point(v, i) for v in variants]
        verdicts = [_closed_for_every_speed(point, limit) for point in points]
        if all(verdict[0] for verdict in verdicts):
            rows = _names(problem, verdicts[0][1:])
            shortfall = _passing_shortfall(problem, points, [verdict[1:] for verdict in verdicts])
            return Feasibility(False, Obstruction.PATH, s, rows, _with_shortfall(
                f"no path speed ṡ > 0 admits a path acceleration there (limits in conflict: {', '.join(rows)})",
                shortfall, s), shortfall)
    return Feasibility(True)


def infeasible_solution(feasibility: Feasibility, setup_s: float = 0.0) -> Solution:
    """A method's answer when the presolve finds no parameterization: ``infeasible`` with where."""
    return Solution(Status.INFEASIBLE, feasibility.reason(), setup_s=setup_s,
                    details={"infeasible": feasibility.as_record()})


def unreachable_boundary(problem: PathProblem, braking_speed_at_start: float,
                         fastest_speed_at_end: float) -> Feasibility | None:
    """A boundary speed no motion can have, judged from two phase curves that ran the whole path.

    Parameters
    ----------
    braking_speed_at_start
        ṡ at s = 0 of the maximum-deceleration curve integrated backward from (1, ṡ_end) that
        reached s = 0 (NaN if it did not): any faster start cannot brake in time.
    fastest_speed_at_end
        ṡ at s = 1 of the maximum-acceleration curve from (0, ṡ_start) that reached s = 1 (NaN if
        it did not): no motion arrives faster.
    """
    tolerance = 1e-9
    if problem.start_path_speed > braking_speed_at_start * (1.0 + tolerance):
        return Feasibility(False, Obstruction.START, 0.0, (), f"the start path speed {problem.start_path_speed:g} is "
                           f"above the braking curve from the end (at most {braking_speed_at_start:.6g} at s=0)")
    if problem.end_path_speed > fastest_speed_at_end * (1.0 + tolerance):
        return Feasibility(False, Obstruction.END, 1.0, (), f"the end path speed {problem.end_path_speed:g} is above "
                           f"the fastest arrival from the start (at most {fastest_speed_at_end:.6g} at s=1)")
    return None
