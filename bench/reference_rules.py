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

    ``orders`` are the exponents of the measured error expansion T(N) = T* + Σ c_k N^(-p_k);
    ``method_with_friction`` replaces ``method`` on problems with viscous friction.
    """

    method: str
    grids: tuple[int, ...]
    orders: tuple[int, ...]
    method_with_friction: str | None = None
    options: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    options_with_friction: Mapping[str, Any] | None = None
    """The options of ``method_with_friction`` (None: ``options``)."""

    def method_for(self, viscous: bool) -> tuple[str, Mapping[str, Any]]:
        """The method and its options for a problem with (``viscous``) or without viscous friction."""
        if viscous and self.method_with_friction:
            options = self.options if self.options_with_friction is None else self.options_with_friction
            return self.method_with_friction, options
        return self.method, self.options


GRID_RULES = {
    # toppra converges at first order with a second-order correction (successive differences of
    # T(N) fall by 1.94, 1.95, 1.97, 1.99 on planar_2r_mvc from N = 500 to 16000), plus a term
    # that GROWS with N: its forward pass lowers every x_{i+1} by TINY = 1e-8, so on the point
    # mass, where the first-order terms vanish, T(N) − T* doubles with N (ratios 0.507 … 0.503,
    # 1.7e-6 relative at N = 16000). Removing N¹, N⁻¹ and N⁻² takes four grids.
    "toppra_extrapolated": GridRule("toppra", (2000, 4000, 8000, 16000), (-1, 1, 2), "toppra-viscous"),
    # The casadi transcription (scheme hermite) is second order (ratios 4.04, 4.26 on the point
    # mass, 5.85, 4.37 on ur5-s1-rigid); Ipopt's default acceptable_tol (1e-7) leaves errors
    # growing with N on the viscous problems (T(4000) > T(2000) by 1e-5 on z1-s1-drives), so the
    # reference solves run to a 1e-12 tolerance. With viscous friction the knots are graded
    # towards a rest end with power 1 (s ~ u², so √b is smooth in u): with the method's default
    # power 2, T(N) rose again beyond N = 2000 on planar_2r-s0-drives and the extrapolation
    # stayed 4e-6 … 6e-6 from switching-robust on planar_2r-s0-drives and ur5-s0-drives; with
    # power 1 it lies 7e-8 and 3.4e-7 from it.
    "casadi_extrapolated": GridRule("casadi", (1000, 2000, 4000), (2, 3),
                                    options={"tolerance": 1e-12, "rest_grading": 1.0}),
    # The same transcription at moderate N, for references that scale (issue 28): HiGHS's LP
    # (casadi-highs: T(N) within 1e-8 of Ipopt's at N = 100 … 400 on ur5-s0) without viscous friction,
    # Ipopt as above with it. Tuned on sweep-ur5-panda-100's first six paths: T(N) − T* falls by
    # 5.45, 4.00, 4.61, 4.15 from N = 100 to 1600 on ur5-s0 (switching points between the
    # gridpoints: no clean expansion), and N = 400, 800, 1600 with (2, 3) lay within 1e-6 of
    # switching-robust on 5 of 6 (5.1e-6 on ur5-s1) at 1.3–2.0 CPU-s, where N = 200, 400, 800
    # did on 1 of 6, and toppra at N = 1000 … 8000 (orders 1, 2, 3) on 0 of 7.
    "casadi_moderate": GridRule("casadi-highs", (400, 800, 1600), (2, 3), "casadi",
                                options_with_friction={"tolerance": 1e-12, "rest_grading": 1.0}),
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
DEFAULT_SWEEP_SET = "fast"
"""The set ``toppbench sweep`` writes into its suites without drives (viscous friction): with
them its second family is Ipopt, above the per-path budget, and the suites keep ``full``."""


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
