"""The reference optima's candidates and their families: what a suite may ask for, and how each is computed.

The rules the suite files are checked against (:mod:`toppbench.suite`) and the reference optima
are computed by (:mod:`toppbench.reference`), apart from both so that neither imports the other.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from toppbench.problem_file import ProblemError


@dataclass(frozen=True)
class GridRule:
    """How a grid method's durations are extrapolated to N → ∞ (see :func:`toppbench.reference.extrapolate`).

    ``orders`` are the exponents of the measured error expansion T(N) = T* + Σ c_k N^(-p_k) on
    ``grids``; ``orders_at_stops`` replace them on a path with a stop inside it;
    ``velocity_grading`` (β of :mod:`toppbench.graded_path`, 0: none) grades the grid towards
    the path's ends on problems with joint velocity limits; ``with_friction`` is the rule used
    instead on problems with viscous friction (None: this one).
    """

    method: str
    grids: tuple[int, ...]
    orders: tuple[int, ...]
    options: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    orders_at_stops: tuple[int, ...] | None = None
    velocity_grading: float = 0.0
    with_friction: GridRule | None = None

    def for_friction(self, viscous: bool) -> GridRule:
        """The rule for a problem with (``viscous``) or without viscous friction."""
        return self.with_friction if viscous and self.with_friction is not None else self

    def orders_for(self, stops: bool) -> tuple[int, ...]:
        """The orders removed on a path with (``stops``) or without a stop inside it."""
        return self.orders_at_stops if stops and self.orders_at_stops is not None else self.orders

    def grading_for(self, velocity_limited: bool) -> float:
        """β of the grid's grading towards the ends (0: a uniform grid in s)."""
        return self.velocity_grading if velocity_limited else 0.0


_IPOPT_REFERENCE = {"tolerance": 1e-12, "rest_grading": 1.0}
"""casadi's (Ipopt's) options for reference solves (why: :data:`GRID_RULES`)."""

GRID_RULES = {
    # toppra converges at first order with a second-order correction (successive differences of
    # T(N) fall by 1.94, 1.95, 1.97, 1.99 on planar_2r_mvc from N = 500 to 16000), plus a term
    # that GROWS with N: its forward pass lowers every x_{i+1} by TINY = 1e-8, so on the point
    # mass, where the first-order terms vanish, T(N) − T* doubles with N (ratios 0.507 … 0.503,
    # 1.7e-6 relative at N = 16000). Removing N¹, N⁻¹ and N⁻² takes four grids.
    "toppra_extrapolated": GridRule("toppra", (2000, 4000, 8000, 16000), (-1, 1, 2),
                                    with_friction=GridRule("toppra-viscous", (2000, 4000, 8000, 16000), (-1, 1, 2))),
    # The casadi transcription (scheme hermite) is second order (ratios 4.04, 4.26 on the point
    # mass, 5.85, 4.37 on ur5-s1-rigid); Ipopt's default acceptable_tol (1e-7) leaves errors
    # growing with N on the viscous problems (T(4000) > T(2000) by 1e-5 on z1-s1-drives), so the
    # reference solves run to a 1e-12 tolerance. With viscous friction the knots are graded
    # towards a rest end with power 1 (s ~ u², so √b is smooth in u): with the method's default
    # power 2, T(N) rose again beyond N = 2000 on planar_2r-s0-drives and the extrapolation
    # stayed 4e-6 … 6e-6 from switching-robust on planar_2r-s0-drives and ur5-s0-drives; with
    # power 1 it lies 7e-8 and 3.4e-7 from it.
    "casadi_extrapolated": GridRule("casadi", (1000, 2000, 4000), (2, 3), _IPOPT_REFERENCE),
    # The same transcription at moderate N, for references that scale (issue 28): HiGHS's LP
    # (casadi-highs: T(N) within 1e-8 of Ipopt's at N = 100 … 400 on ur5-s0) without viscous friction,
    # Ipopt as above with it. Tuned on sweep-ur5-panda-100's first six paths: T(N) − T* falls by
    # 5.45, 4.00, 4.61, 4.15 from N = 100 to 1600 on ur5-s0 (switching points between the
    # gridpoints: no clean expansion), and N = 400, 800, 1600 with (2, 3) lay within 1e-6 of
    # switching-robust on 5 of 6 (5.1e-6 on ur5-s1) at 1.3–2.0 CPU-s, where N = 200, 400, 800
    # did on 1 of 6, and toppra at N = 1000 … 8000 (orders 1, 2, 3) on 0 of 7.
    # At a stop inside the path (dq/ds = 0, d²q/ds² jumps) the transcription is first order:
    # on ur10-s7300001-repeat T(N) − T(2N) halves with each doubling from N = 100 to 6400, and
    # orders (1, 2) on N = 400, 800, 1600 lie +4e-7 (ur10-s7300001-repeat) and +2e-7
    # (panda-s7300002-repeat) from switching-robust where (2, 3) lay +9.7e-5 and +1.7e-4.
    # With joint velocity limits the rest ends' acceleration layers are shorter than a grid
    # interval (T(N) − T* halves per doubling up to N = 1600 on ur3-s7200000 with velocity and
    # acceleration limits, see toppbench.graded_path): graded with β = 0.99 the extrapolation lies
    # +6.7e-7 and −8.7e-7 from switching-robust on ur3-s7200000 and kinova-s7200000 (+1.9e-4 and
    # +1.0e-4 on the uniform grid; β = 0.95: +2.8e-6 on ur3).
    # With viscous friction (Ipopt, ~linear CPU in N: 0.7, 1.7, 3.5 s at N = 400, 800, 1600 on
    # ur5-s7100001-drives) two grids, N = 400 and 800, removing c/N² only: on six paths of the
    # catalog arms' drives sweep (kinova, panda, ur5, seeds 7100000-1) they lay −4.3e-6 …
    # +1.4e-6 from switching-robust (N = 400, 800, 1600 with (2, 3): −3e-7 … +1.6e-6, 2.4x
    # the CPU; N = 200, 400, 800 with (2, 3): −5.5e-6 … +3.5e-6).
    "casadi_moderate": GridRule("casadi-highs", (400, 800, 1600), (2, 3), orders_at_stops=(1, 2),
                                velocity_grading=0.99,
                                with_friction=GridRule("casadi", (400, 800), (2,), _IPOPT_REFERENCE)),
}

# Candidates that share code are one family: their agreement confirms nothing.
FAMILIES = {
    "closed_form": "closed_form",
    "switching": "switching",
    "switching_robust": "switching",
    "toppra_extrapolated": "toppra",
    "casadi_extrapolated": "casadi",
    "casadi_moderate": "casadi",
}
ORDER = ("closed_form", "switching_robust", "switching", "toppra_extrapolated", "casadi_extrapolated",
         "casadi_moderate")
"""The order of the table's columns and of :func:`toppbench.reference.decide`'s anchors: within a
family the first (the most accurate) candidate represents it."""
CANDIDATES = tuple(FAMILIES)
"""Every candidate; a suite's ``[references]`` picks from them."""
FULL = ("closed_form", "switching", "switching_robust", "toppra_extrapolated", "casadi_extrapolated")
"""The default candidates (a suite without ``[references]``): every family at its finest grids."""
CANDIDATE_SETS = {
    "full": FULL,
    # A verified switching-robust answer (feasible: an upper bound on T*) against the casadi
    # transcription at moderate N, extrapolated: see docs/benchmark.md, "References that scale".
    "fast": ("switching_robust", "casadi_moderate"),
}
"""Named candidate sets: a suite's ``[references] set = NAME``, or ``--candidates NAME``."""
TIE_BREAKER = "toppra_extrapolated"
"""The family computed in addition when a row's chosen candidates confirm no reference but one of
them gave a value (if it is not among them): a third independent estimate decides between two
that disagree, or stands in for one that gave no answer (switching-robust failing on a feasible
path), at its cost only on those rows. A row where no candidate answers (most likely an
infeasible path) does not compute it."""
DEFAULT_SWEEP_SET = "fast"
"""The set ``toppbench sweep`` writes into its suites (with or without drives, velocity limits, stops)."""


def check_reference_candidates(names: Any, field: str) -> tuple[str, ...]:
    """Validated reference candidates (a suite's ``references.candidates``, or ``--candidates``),
    in the canonical order of :data:`CANDIDATES`.

    A reference is confirmed only by two method families, so a choice within one family could
    never confirm one and is refused.

    Raises
    ------
    ProblemError
        ``field`` and what is wrong, in one line.
    """
    valid = ", ".join(CANDIDATES)
    if not isinstance(names, list) or not names:
        raise ProblemError(f"{field}: expected a list of candidate names (valid: {valid})")
    for name in names:
        if not isinstance(name, str) or name not in CANDIDATES:
            raise ProblemError(f"{field}: unknown candidate {name!r} (valid: {valid})")
        if names.count(name) > 1:
            raise ProblemError(f"{field}: {name!r} is listed twice")
    if len({FAMILIES[name] for name in names}) < 2:
        raise ProblemError(f"{field}: a reference needs candidates of two method families to be confirmed "
                           f"(families: {', '.join(f'{k}={v}' for k, v in FAMILIES.items())}), got {', '.join(names)}")
    return tuple(name for name in CANDIDATES if name in names)


def candidate_set(name: Any, field: str) -> tuple[str, ...]:
    """The candidates of a named set (:data:`CANDIDATE_SETS`).

    Raises
    ------
    ProblemError
        ``field`` and the valid names, in one line.
    """
    if not isinstance(name, str) or name not in CANDIDATE_SETS:
        raise ProblemError(f"{field}: unknown candidate set {name!r} (valid: {', '.join(CANDIDATE_SETS)})")
    return CANDIDATE_SETS[name]
