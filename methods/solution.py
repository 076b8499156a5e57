"""What a method returns: a status and a phase profile ṡ(s) (its time law: :mod:`toppbench.methods.time_law`).

Two kinds of profile share one interface (``s``, ``path_velocity``, ``time_law()`` with
``duration``, ``knot_times``, ``sample(times)``, ``uniform_times``): :class:`PhaseProfile`, constant
s̈ between knots (what grid methods produce), and :class:`SmoothPhaseProfile`, ṡ and one-sided s̈
at every knot with a high-order time law (what integration methods produce).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from toppbench.methods.delivered import DeliveredTrajectory
from toppbench.methods.time_law import ConstantAccelerationTimeLaw, HermiteTimeLaw

ACCEPTED_VIOLATION = 1e-3
"""The relative limit violation the verifier accepts by default, and the one a method's own
check allows before it says ``ok``: one figure, so that the two draw the line in the same place
(a method stricter than the verifier would say ``failed`` for answers the benchmark accepts)."""


class Status(str, enum.Enum):
    """A method's own verdict. The verifier decides success independently."""

    OK = "ok"
    INFEASIBLE = "infeasible"
    FAILED = "failed"
    UNSUPPORTED = "unsupported"
    ERROR = "error"
    TIMEOUT = "timeout"


def _checked_knots(s: np.ndarray, path_velocity: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Read-only float copies of knots and path speeds, validated as every profile needs them."""
    s = np.array(s, dtype=float)
    sd = np.array(path_velocity, dtype=float)
    if s.ndim != 1 or s.shape != sd.shape or s.size < 2:
        raise ValueError("a phase profile needs s and path_velocity of the same shape (K,), K >= 2")
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(sd))):
        raise ValueError("a phase profile must be finite")
    if np.any(np.diff(s) <= 0.0):
        raise ValueError("phase profile s must be strictly increasing")
    if np.any(sd < 0.0):
        raise ValueError("phase profile path_velocity must be >= 0")
    s.setflags(write=False)
    sd.setflags(write=False)
    return s, sd


@dataclass(frozen=True)
class PhaseProfile:
    """Path speed ṡ at strictly increasing path positions s, constant s̈ between them.

    This is what grid methods produce: ṡ² linear in s on each interval.

    Parameters
    ----------
    s
        Shape (K,), K >= 2, strictly increasing.
    path_velocity
        Shape (K,), ṡ >= 0 and finite.
    """

    s: np.ndarray
    path_velocity: np.ndarray

    def __post_init__(self) -> None:
        s, sd = _checked_knots(self.s, self.path_velocity)
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "path_velocity", sd)

    @property
    def knot_count(self) -> int:
        return int(self.s.size)

    def time_law(self) -> ConstantAccelerationTimeLaw:
        return ConstantAccelerationTimeLaw(self)


@dataclass(frozen=True)
class SmoothPhaseProfile:
    """A high-order phase profile: ṡ and one-sided s̈ at every knot.

    On each interval [s_k, s_k+1], b = ṡ² is the cubic Hermite interpolant of b_k, b_k+1 and
    b' = 2 s̈ at both ends (so a quadratic b, i.e. s̈ linear in s, is represented exactly). An s̈
    jump at a knot is given by the two one-sided values of the neighbouring intervals. This is
    what integration methods produce from their own steps, where the dynamics give s̈ exactly.

    Parameters
    ----------
    s
        Shape (K,), K >= 2, strictly increasing.
    path_velocity
        Shape (K,), ṡ >= 0 and finite.
    path_acceleration_start
        Shape (K-1,): s̈ just after s_k (the right limit at the start of interval k).
    path_acceleration_end
        Shape (K-1,): s̈ just before s_k+1 (the left limit at the end of interval k).
    """

    s: np.ndarray
    path_velocity: np.ndarray
    path_acceleration_start: np.ndarray
    path_acceleration_end: np.ndarray

    def __post_init__(self) -> None:
        s, sd = _checked_knots(self.s, self.path_velocity)
        start = np.array(self.path_acceleration_start, dtype=float)
        end = np.array(self.path_acceleration_end, dtype=float)
        if start.shape != (s.size - 1,) or end.shape != (s.size - 1,):
            raise ValueError("path_acceleration_start and path_acceleration_end need shape (K-1,)")
        if not (np.all(np.isfinite(start)) and np.all(np.isfinite(end))):
            raise ValueError("a phase profile must be finite")
        start.setflags(write=False)
        end.setflags(write=False)
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "path_velocity", sd)
        object.__setattr__(self, "path_acceleration_start", start)
        object.__setattr__(self, "path_acceleration_end", end)

    @classmethod
    def from_knots(cls, s: np.ndarray, path_velocity: np.ndarray, path_acceleration: np.ndarray) -> SmoothPhaseProfile:
        """A profile whose s̈ is continuous: ``path_acceleration`` of shape (K,) at the knots."""
        sdd = np.asarray(path_acceleration, dtype=float)
        if sdd.ndim != 1 or sdd.size != np.size(s):
            raise ValueError("path_acceleration needs shape (K,), like s")
        return cls(s, path_velocity, sdd[:-1], sdd[1:])

    @property
    def knot_count(self) -> int:
        return int(self.s.size)

    def time_law(self) -> HermiteTimeLaw:
        return HermiteTimeLaw(self)


Profile = PhaseProfile | SmoothPhaseProfile
"""Either kind of phase profile; both give a :class:`TimeLaw` through ``time_law()``."""


@dataclass(frozen=True)
class Solution:
    """A method's answer to one path problem.

    Parameters
    ----------
    status
        The method's own verdict.
    message
        Why, in one line (empty when ok).
    profile
        The phase profile, or None when the method has none to give.
    setup_s, solve_s
        CPU seconds spent preparing (e.g. building an NLP, evaluating path coefficients) and
        solving.
    details
        Method-specific records: switching points, determining joints, iterations, ...
    delivered
        The joint trajectory the method's library hands its user, when it builds one (judged
        apart from the profile, see :mod:`toppbench.methods.delivered`); None otherwise.
    """

    status: Status
    message: str = ""
    profile: Profile | None = None
    setup_s: float = 0.0
    solve_s: float = 0.0
    details: Mapping[str, Any] = field(default_factory=dict)
    delivered: DeliveredTrajectory | None = None

    @property
    def duration(self) -> float | None:
        """The method's duration by the time law of its profile (None without a profile)."""
        if self.profile is None:
            return None
        try:
            return self.profile.time_law().duration
        except ValueError:
            return None
