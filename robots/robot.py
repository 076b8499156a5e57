"""A robot arm with its drives: a Pinocchio model plus the drive terms of the paper's eq. (7).

Kulakov et al. (2007) write the dynamics of arm plus drives as

    Ā(q) q̈ + q̇ᵀ B̄(q) q̇ + K̄ q̇ + C̄(q) = Q,      |Q_j| <= Q_jmax

where ``Ā = A + zᵀz A_d`` adds the rotor inertia reflected through the gearing (Pinocchio's
``model.armature``), ``K̄`` is viscous friction, and ``C̄`` the potential (gravity) forces.
We add Coulomb friction ``coulomb_friction * sign(q̇)``, which real joints have and the paper
does not model.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from toppbench.robots.configuration import CONTINUOUS_PATH_RANGE, JointCoordinates


def _frozen(values: np.ndarray) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class Robot:
    """A manipulator whose joints are all one-DOF: revolute, prismatic or continuous.

    Every state (q, q̇, q̈) holds one number per joint; a continuous joint's q is its angle
    (unbounded), which :class:`~toppbench.robots.configuration.JointCoordinates` turns into
    Pinocchio's (cos, sin) in every dynamics call below.

    Parameters
    ----------
    name
        Catalog name or URDF stem.
    model
        Pinocchio model; its ``armature`` already holds the reflected rotor inertia, and
        Pinocchio's ``rnea`` and ``crba`` include it (so it is never added a second time here).
    torque_limit, viscous_friction, coulomb_friction
        Shape (n,). Joint torque (force) bound, viscous coefficient (N·m·s/rad or N·s/m) and
        Coulomb friction magnitude.
    velocity_limit, acceleration_limit
        Shape (n,) or None (no such limit): bounds on |q̇_j| and |q̈_j|.
    """

    name: str
    model: pin.Model
    torque_limit: np.ndarray
    viscous_friction: np.ndarray
    coulomb_friction: np.ndarray
    velocity_limit: np.ndarray | None = None
    acceleration_limit: np.ndarray | None = None
    _data: pin.Data = field(init=False, repr=False, compare=False)
    _coordinates: JointCoordinates = field(init=False, repr=False, compare=False)
    _pool: object = field(init=False, repr=False, compare=False, default=None)
    """Pinocchio's ModelPool for :meth:`rnea_batch`, built on first use; it does not pickle, so
    :meth:`__getstate__` leaves it out and an unpickled robot builds its own."""

    def __post_init__(self) -> None:
        n = self.model.nv
        try:
            object.__setattr__(self, "_coordinates", JointCoordinates.of(self.model))
        except ValueError as error:
            raise ValueError(f"robot {self.name!r}: {error}") from None
        for label in ("torque_limit", "viscous_friction", "coulomb_friction"):
            value = _frozen(getattr(self, label))
            if value.shape != (n,):
                raise ValueError(f"robot {self.name!r}: {label} must have length {n}")
            object.__setattr__(self, label, value)
        for label in ("velocity_limit", "acceleration_limit"):
            if getattr(self, label) is not None:
                value = _frozen(getattr(self, label))
                if value.shape != (n,) or np.any(value <= 0.0):
                    raise ValueError(f"robot {self.name!r}: {label} must have {n} values > 0")
                object.__setattr__(self, label, value)
        object.__setattr__(self, "_data", self.model.createData())

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_pool"] = None
        return state

    # ------------------------------------------------------------------ description
    @property
    def dof(self) -> int:
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        return [str(self.model.names[i]) for i in range(1, self.model.njoints)]

    @property
    def armature(self) -> np.ndarray:
        """Reflected rotor inertia per joint. Shape (n,)."""
        return _frozen(self.model.armature)

    @property
    def continuous_joints(self) -> np.ndarray:
        """Which joints are continuous (unbounded revolute). Shape (n,), bool."""
        return self._coordinates.continuous

    @property
    def lower_position_limit(self) -> np.ndarray:
        """Shape (n,): the model's lower joint limits; -inf on a continuous joint."""
        return _frozen(self._coordinates.position_limits(self.model)[0])

    @property
    def upper_position_limit(self) -> np.ndarray:
        """Shape (n,): the model's upper joint limits; +inf on a continuous joint."""
        return _frozen(self._coordinates.position_limits(self.model)[1])

    @property
    def path_range(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper), each shape (n,): the joint ranges random paths are drawn in.

        The position limits, and [-π, π] (:data:`~toppbench.robots.configuration.CONTINUOUS_PATH_RANGE`)
        on a continuous joint, which has none.
        """
        lower, upper = self._coordinates.position_limits(self.model)
        lower[self.continuous_joints], upper[self.continuous_joints] = -CONTINUOUS_PATH_RANGE, CONTINUOUS_PATH_RANGE
        return _frozen(lower), _frozen(upper)

    def configuration(self, q: np.ndarray) -> np.ndarray:
        """Pinocchio's configuration for joint coordinates ``q``, shape (n,) or (N, n) -> (nq,) or
        (N, nq); ``q`` itself on a robot without continuous joints."""
        return self._coordinates.configuration(q)

    @property
    def has_viscous_friction(self) -> bool:
        return bool(np.any(self.viscous_friction != 0.0))

    @property
    def has_kinematic_limits(self) -> bool:
        return self.velocity_limit is not None or self.acceleration_limit is not None

    @property
    def has_coulomb_friction(self) -> bool:
        return bool(np.any(self.coulomb_friction != 0.0))

    # ------------------------------------------------------------------ dynamics
    def rnea(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """Rigid-body inverse dynamics with armature (Pinocchio RNEA) for ONE state. Shape (n,)."""
        return pin.rnea(self.model, self._data, self.configuration(q), qd, qdd).copy()

    def rnea_batch(self, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
        """:meth:`rnea` for N states in one Pinocchio call, bitwise the same values. Shape (N, n).

        Parameters
        ----------
        q, qd, qdd
            Shape (N, n).

        Pinocchio's ``rneaInParallel`` on one thread (the benchmark pins every method to one);
        a Pinocchio without it gets the loop over :meth:`rnea`.
        """
        q, qd, qdd = (np.ascontiguousarray(a, dtype=float) for a in (q, qd, qdd))
        batch = getattr(pin, "rneaInParallel", None)
        if batch is None or q.shape[0] == 0:
            return np.array([self.rnea(*state) for state in zip(q, qd, qdd)]).reshape(q.shape)
        configuration = np.ascontiguousarray(self.configuration(q))
        if self._pool is None:
            object.__setattr__(self, "_pool", pin.ModelPool(self.model, 1))
        tau = np.empty(q.shape)
        # The transposes are the (nq or n, N) column-major batches Pinocchio takes, without a copy.
        batch(1, self._pool, configuration.T, qd.T, qdd.T, tau.T)
        return tau

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q), armature included, for one configuration. Shape (n, n)."""
        mass = pin.crba(self.model, self._data, self.configuration(q)).copy()
        return np.triu(mass) + np.triu(mass, 1).T  # Pinocchio fills the upper triangle only

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque for one configuration. Shape (n,)."""
        return pin.computeGeneralizedGravity(self.model, self._data, self.configuration(q)).copy()

    def inverse_dynamics(
        self,
        q: np.ndarray,
        qd: np.ndarray,
        qdd: np.ndarray,
        motion_direction: np.ndarray | None = None,
    ) -> np.ndarray:
        """Joint torques of eq. (7) plus Coulomb friction.

        ``tau = M(q) qdd + C(q, qd) qd + g(q) + K qd + F_c sign(qd)``, with the armature inside
        ``M`` (Pinocchio's RNEA adds it).

        Parameters
        ----------
        q, qd, qdd
            Shape (n,) for one state or (N, n) for N states.
        motion_direction
            Same shape as ``qd`` or None. Where a joint is at rest (``qd == 0``), Coulomb
            friction is set-valued; this gives the sign to use there, e.g. the one-sided limit
            of ``sign(qd)`` as a path leaves or reaches rest. Default: 0 (no friction at rest).

        Returns
        -------
        np.ndarray
            Joint torques, same shape as ``q``.
        """
        q = np.asarray(q, dtype=float)
        qd = np.asarray(qd, dtype=float)
        qdd = np.asarray(qdd, dtype=float)
        single = q.ndim == 1
        q2, qd2, qdd2 = (np.atleast_2d(a) for a in (q, qd, qdd))
        tau = np.empty_like(q2)
        configuration = self.configuration(q2)
        for i in range(q2.shape[0]):
            tau[i] = pin.rnea(self.model, self._data, configuration[i], qd2[i], qdd2[i])
        direction = np.sign(qd2)
        if motion_direction is not None:
            at_rest = direction == 0.0
            direction = np.where(at_rest, np.sign(np.atleast_2d(motion_direction)), direction)
        tau += self.viscous_friction * qd2 + self.coulomb_friction * direction
        return tau[0] if single else tau


def with_drives(
    name: str,
    model: pin.Model,
    torque_limit: np.ndarray | None = None,
    armature: np.ndarray | None = None,
    viscous_friction: np.ndarray | None = None,
    coulomb_friction: np.ndarray | None = None,
    velocity_limit: np.ndarray | None = None,
    acceleration_limit: np.ndarray | None = None,
) -> Robot:
    """Make a :class:`Robot` from a model, copying the model so the caller's is untouched.

    ``torque_limit`` defaults to the model's effort limit; the drive terms default to 0.
    """
    model = pin.Model(model)
    n = model.nv
    zeros = np.zeros(n)
    model.armature = np.array(zeros if armature is None else armature, dtype=float)
    limit = np.array(model.effortLimit if torque_limit is None else torque_limit, dtype=float)
    return Robot(
        name=name,
        model=model,
        torque_limit=limit,
        viscous_friction=zeros if viscous_friction is None else viscous_friction,
        coulomb_friction=zeros if coulomb_friction is None else coulomb_friction,
        velocity_limit=velocity_limit,
        acceleration_limit=acceleration_limit,
    )
