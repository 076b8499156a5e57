"""What a method returns: a status, a phase profile ṡ(s), and the time law it implies."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np


class Status(str, enum.Enum):
    """A method's own verdict. The verifier decides success independently."""

    OK = "ok"
    INFEASIBLE = "infeasible"
    FAILED = "failed"
    UNSUPPORTED = "unsupported"
    ERROR = "error"
    TIMEOUT = "timeout"


@dataclass(frozen=True)
class PhaseProfile:
    """Path speed ṡ at strictly increasing path positions s.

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
        s = np.array(self.s, dtype=float)
        sd = np.array(self.path_velocity, dtype=float)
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
        object.__setattr__(self, "s", s)
        object.__setattr__(self, "path_velocity", sd)

    def time_law(self) -> "TimeLaw":
        return TimeLaw(self)


class TimeLaw:
    """The time law of a phase profile, exact for ṡ² linear in s between samples.

    On each interval [s_k, s_k+1] the path acceleration is the constant
    ``s̈_k = (ṡ_k+1² − ṡ_k²) / (2 (s_k+1 − s_k))`` and the interval takes
    ``2 (s_k+1 − s_k) / (ṡ_k + ṡ_k+1)`` seconds.

    Raises
    ------
    ValueError
        If two consecutive samples are both at rest (the motion would never leave).
    """

    def __init__(self, profile: PhaseProfile) -> None:
        s, sd = profile.s, profile.path_velocity
        ds = np.diff(s)
        speed_sum = sd[:-1] + sd[1:]
        if np.any(speed_sum <= 0.0):
            k = int(np.argmax(speed_sum <= 0.0))
            raise ValueError(f"profile is at rest on the whole interval s=[{s[k]:.6g}, {s[k + 1]:.6g}]")
        self.s = s
        self.path_velocity = sd
        self.path_acceleration = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        """Constant s̈ on each interval. Shape (K-1,)."""
        self.knot_times = np.concatenate(([0.0], np.cumsum(2.0 * ds / speed_sum)))
        """Time at each sample. Shape (K,)."""

    @property
    def duration(self) -> float:
        return float(self.knot_times[-1])

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """s, ṡ, s̈ at the given times (clipped to [0, duration]), each of shape (M,).

        At a sample time on a knot, s̈ is the one of the interval starting there (the last
        interval's at the final time).
        """
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        k = np.searchsorted(self.knot_times, t, side="right") - 1
        k = np.clip(k, 0, self.s.size - 2)
        tau = t - self.knot_times[k]
        sdd = self.path_acceleration[k]
        sd = self.path_velocity[k] + sdd * tau
        s = self.s[k] + self.path_velocity[k] * tau + 0.5 * sdd * tau**2
        # Round-off may step a hair past the next knot; keep s monotone and in range.
        s = np.minimum(s, self.s[k + 1])
        sd = np.maximum(sd, 0.0)
        return s, sd, sdd

    def uniform_times(self, dt: float | None = None, count: int | None = None) -> np.ndarray:
        """Times from 0 to the duration, both included: step ``dt``, or ``count`` samples."""
        if count is None:
            if dt is None or dt <= 0.0:
                raise ValueError("give dt > 0 or count >= 2")
            count = int(np.ceil(self.duration / dt)) + 1
        return np.linspace(0.0, self.duration, max(int(count), 2))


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
    """

    status: Status
    message: str = ""
    profile: PhaseProfile | None = None
    setup_s: float = 0.0
    solve_s: float = 0.0
    details: Mapping[str, Any] = field(default_factory=dict)

    @property
    def duration(self) -> float | None:
        """The method's duration by the time law of its profile (None without a profile)."""
        if self.profile is None:
            return None
        try:
            return self.profile.time_law().duration
        except ValueError:
            return None
