"""What a library hands its user: the joint trajectory q(t) it builds from its own answer.

toppbench judges every method's phase profile through its own time law. A library's user runs
the library's own trajectory instead — toppra's ``compute_trajectory()`` spline, Drake's s(t)
composed with the path, C++ toppra's parametrizer — which may differ from that reading between
gridpoints. A method may attach it to its :class:`~toppbench.methods.solution.Solution` as
``delivered``; the benchmark judges it apart (``delivered_*`` columns), never in place of the
profile. It is built on first use, outside the method's timed solve.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

JointSampler = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""times (M,) -> q, q̇, q̈, each of shape (M, n)."""


@dataclass(frozen=True)
class DeliveredTrajectory:
    """A library's own joint trajectory on [0, ``duration``].

    Parameters
    ----------
    library
        Who built it, e.g. ``"toppra compute_trajectory()"``; named in the verifier's message.
    build
        Called once, on first use: returns ``(duration, sampler)``, the trajectory's own end
        time and a function from times (M,) to q, q̇, q̈ of shape (M, n) each. Building it is
        kept out of the method's timed solve (a library's spline fit is not the parameterization).
    """

    library: str
    build: Callable[[], tuple[float, JointSampler]]
    _built: list[Any] = field(default_factory=list, repr=False, compare=False)

    def _trajectory(self) -> tuple[float, JointSampler]:
        if not self._built:
            self._built.append(self.build())
        return self._built[0]

    @property
    def duration(self) -> float:
        """The trajectory's end time (s), as the library reports it."""
        return float(self._trajectory()[0])

    def sample(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """q, q̇, q̈ at ``times`` (M,), each of shape (M, n), as the library evaluates them."""
        q, dq, ddq = self._trajectory()[1](np.asarray(times, dtype=float))
        return tuple(np.asarray(a, dtype=float).reshape(len(times), -1) for a in (q, dq, ddq))  # type: ignore[return-value]
