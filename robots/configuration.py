"""Joint coordinates of a path and Pinocchio's configuration vector: the one place they meet.

A path q(s) holds one number per joint: an angle (rad) or a position (m). Pinocchio stores most
joints the same way, but a continuous joint (an unbounded revolute, ``JointModelRUBX/Y/Z``,
``JointModelRevoluteUnboundedUnaligned``) as the unit vector (cos θ, sin θ): nq = 2, nv = 1.
Velocities and accelerations are one number per joint in both. Every Pinocchio call that takes
a configuration goes through :meth:`JointCoordinates.configuration`; on a robot without
continuous joints it returns its argument unchanged, so those robots' answers are bitwise what
they were before continuous joints existed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

CONTINUOUS_JOINT_TYPES = frozenset(
    ("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"))
"""Pinocchio's continuous (unbounded revolute) joints: nq = 2 (cos θ, sin θ), nv = 1."""

CONTINUOUS_PATH_RANGE = np.pi
"""Half-width (rad) of the range, centred on 0, that random paths are drawn in on a continuous
joint: one full turn, [-π, π] (so the default ``range_fraction`` 0.5 draws in ±π/2, as it draws
in ±π on UR5's ±2π joints)."""


def check_joints(model: pin.Model) -> None:
    """Refuse a model with a joint other than one-DOF revolute, prismatic or continuous.

    Raises
    ------
    ValueError
        One line naming the first such joint (e.g. a floating or planar joint) and its sizes.
    """
    for index in range(1, model.njoints):
        joint = model.joints[index]
        if joint.nv == 1 and (joint.nq == 1 or joint.shortname() in CONTINUOUS_JOINT_TYPES):
            continue
        raise ValueError(
            f"joint {model.names[index]!r} is a {joint.shortname()} (nq={joint.nq}, nv={joint.nv}): every "
            "joint must be one-DOF revolute, prismatic or continuous (floating or planar joints are not supported)")


@dataclass(frozen=True, eq=False)
class JointCoordinates:
    """The map from path coordinates (n per state) to Pinocchio's configuration (nq per state).

    Parameters
    ----------
    continuous
        Shape (n,), bool: which joints are continuous.
    index
        Shape (n,), int: each joint's first entry in Pinocchio's configuration vector (``idx_q``).
    size
        Pinocchio's ``nq``: n plus the number of continuous joints.
    """

    continuous: np.ndarray
    index: np.ndarray
    size: int

    @classmethod
    def of(cls, model: pin.Model) -> JointCoordinates:
        """The coordinates of ``model`` (checked by :func:`check_joints`)."""
        check_joints(model)
        joints = [model.joints[i] for i in range(1, model.njoints)]
        continuous = np.array([joint.nq == 2 for joint in joints], dtype=bool)
        index = np.array([joint.idx_q for joint in joints], dtype=np.intp)
        for array in (continuous, index):
            array.setflags(write=False)
        return cls(continuous, index, int(model.nq))

    @property
    def has_continuous(self) -> bool:
        return bool(self.continuous.any())

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration for joint coordinates ``q``.

        Parameters
        ----------
        q
            Shape (n,) or (N, n): one angle or position per joint.

        Returns
        -------
        np.ndarray
            Shape (nq,) or (N, nq): ``q`` itself when no joint is continuous; else each
            continuous joint's angle θ becomes (cos θ, sin θ).
        """
        if not self.has_continuous:
            return q
        q = np.asarray(q, dtype=float)
        out = np.empty((*q.shape[:-1], self.size))
        plain = ~self.continuous
        out[..., self.index[plain]] = q[..., plain]
        angle = q[..., self.continuous]
        out[..., self.index[self.continuous]] = np.cos(angle)
        out[..., self.index[self.continuous] + 1] = np.sin(angle)
        return out

    def position_limits(self, model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each shape (n,): the model's limits, ∓inf on a continuous joint."""
        lower = np.array(model.lowerPositionLimit, dtype=float)[self.index]
        upper = np.array(model.upperPositionLimit, dtype=float)[self.index]
        lower[self.continuous], upper[self.continuous] = -np.inf, np.inf
        return lower, upper
