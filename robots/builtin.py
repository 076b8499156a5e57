"""Analytic robots defined in code: small models whose optimum can be checked by hand.

Each returns a Pinocchio model whose ``effortLimit`` holds the default torque limit.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

GRAVITY = 9.81


def _rod_inertia(mass: float, length: float, axis_along: int) -> pin.Inertia:
    """Thin uniform rod of the given length along ``axis_along`` starting at the joint."""
    lever = np.zeros(3)
    lever[axis_along] = length / 2.0
    inertia = np.eye(3) * mass * length**2 / 12.0
    inertia[axis_along, axis_along] = 1e-6  # a rod has no inertia about its own axis
    return pin.Inertia(mass, lever, inertia)


def point_mass() -> pin.Model:
    """One prismatic joint along x carrying 2 kg, no gravity, ±10 N, range ±1 m.

    The rest-to-rest optimum over a distance L is bang-bang with acceleration
    a = F/(m + armature): T* = 2 sqrt(L / a).
    """
    model = pin.Model()
    model.gravity = pin.Motion.Zero()
    joint = model.addJoint(
        0,
        pin.JointModelPX(),
        pin.SE3.Identity(),
        "slider",
        max_effort=np.array([10.0]),
        max_velocity=np.array([5.0]),
        min_config=np.array([-1.0]),
        max_config=np.array([1.0]),
    )
    model.appendBodyToJoint(joint, pin.Inertia(2.0, np.zeros(3), np.eye(3) * 1e-3), pin.SE3.Identity())
    model.addBodyFrame("carriage", joint, pin.SE3.Identity(), 0)
    return model


def pendulum() -> pin.Model:
    """One revolute joint about y with a 1 kg, 0.5 m rod; gravity −z. ±8 N·m, range ±π.

    The rod hangs along −z at q = 0; the largest gravity torque, at q = ±π/2, is
    m g l/2 = 2.45 N·m.
    """
    model = pin.Model()
    joint = model.addJoint(
        0,
        pin.JointModelRY(),
        pin.SE3.Identity(),
        "hinge",
        max_effort=np.array([8.0]),
        max_velocity=np.array([10.0]),
        min_config=np.array([-np.pi]),
        max_config=np.array([np.pi]),
    )
    rod = _rod_inertia(1.0, 0.5, axis_along=2)
    # Hang the rod downwards: its centre of mass at z = -0.25.
    rod = pin.Inertia(rod.mass, np.array([0.0, 0.0, -0.25]), rod.inertia)
    model.appendBodyToJoint(joint, rod, pin.SE3.Identity())
    return model


def planar_2r() -> pin.Model:
    """Two revolute joints about y in the vertical x-z plane; links 0.5 m, 2 kg and 1 kg.

    At q = 0 the arm hangs straight down. Limits ±30 and ±12 N·m, ranges ±π.
    """
    model = pin.Model()
    parent = 0
    placement = pin.SE3.Identity()
    for index, (mass, limit) in enumerate(((2.0, 30.0), (1.0, 12.0)), start=1):
        joint = model.addJoint(
            parent,
            pin.JointModelRY(),
            placement,
            f"joint{index}",
            max_effort=np.array([limit]),
            max_velocity=np.array([10.0]),
            min_config=np.array([-np.pi]),
            max_config=np.array([np.pi]),
        )
        rod = _rod_inertia(mass, 0.5, axis_along=2)
        rod = pin.Inertia(rod.mass, np.array([0.0, 0.0, -0.25]), rod.inertia)
        model.appendBodyToJoint(joint, rod, pin.SE3.Identity())
        parent = joint
        placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5]))
    return model
