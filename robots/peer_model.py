"""A robot's Pinocchio model as plain data for other libraries: a joint chain and a URDF text.

The peer methods (``drake-toppra``, ``toppra-cpp``) hand the same robot to another library. The
benchmark's robot is a Pinocchio model — from a catalog URDF with its SRDF's rotor armature,
with joints locked (panda's fingers, z1's gripper), or built in code (``point_mass``,
``pendulum``, ``planar_2r``) — so the one model every method shares is that model, written out
here: each joint's parent, placement in its parent joint's frame, axis, the inertia Pinocchio
attached to it (locked and fixed links already merged) and its armature. Numbers are written
with ``repr`` (17 significant digits); rotations pass through URDF's roll-pitch-yaw (round-off).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np
import pinocchio as pin


class JointKind(enum.Enum):
    """The one-DOF joints a :class:`toppbench.robots.robot.Robot` has."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"


@dataclass(frozen=True)
class ChainJoint:
    """One joint of the chain and the body it moves.

    Parameters
    ----------
    name
        The joint's name in the Pinocchio model.
    parent
        Index of the parent joint in the chain, -1 for the world.
    kind
        Revolute or prismatic.
    axis
        Shape (3,): unit axis in the joint's frame.
    rotation, translation
        Shape (3, 3) and (3,): the joint frame in its parent joint's frame at q = 0.
    mass, center_of_mass, rotational_inertia
        The body's mass, its centre of mass (3,) in the joint frame and its rotational inertia
        about the centre of mass (3, 3), in the joint frame's axes.
    armature
        Reflected rotor inertia of the joint's drive.
    """

    name: str
    parent: int
    kind: JointKind
    axis: np.ndarray
    rotation: np.ndarray
    translation: np.ndarray
    mass: float
    center_of_mass: np.ndarray
    rotational_inertia: np.ndarray
    armature: float


def _axis_and_kind(model: pin.Model, joint_id: int) -> tuple[JointKind, np.ndarray]:
    """From the joint's motion subspace: angular part for a revolute joint, linear for a prismatic one."""
    joint = model.joints[joint_id]
    data = joint.createData()
    joint.calc(data, np.zeros(joint.nq))
    subspace = np.asarray(data.S, dtype=float).reshape(6)
    linear, angular = subspace[:3], subspace[3:]
    if np.linalg.norm(angular) > 0.0 and np.linalg.norm(linear) == 0.0:
        return JointKind.REVOLUTE, angular / np.linalg.norm(angular)
    if np.linalg.norm(linear) > 0.0 and np.linalg.norm(angular) == 0.0:
        return JointKind.PRISMATIC, linear / np.linalg.norm(linear)
    raise ValueError(f"joint {model.names[joint_id]!r} ({joint.shortname()}) is neither revolute nor prismatic")


def joint_chain(model: pin.Model) -> tuple[ChainJoint, ...]:
    """The model's joints in Pinocchio's order (a parent before its children).

    Raises
    ------
    ValueError
        A joint that is not one-DOF revolute or prismatic.
    """
    chain = []
    for joint_id in range(1, model.njoints):
        if model.joints[joint_id].nq != 1 or model.joints[joint_id].nv != 1:
            raise ValueError(f"joint {model.names[joint_id]!r} is not one-DOF")
        kind, axis = _axis_and_kind(model, joint_id)
        placement = model.jointPlacements[joint_id]
        inertia = model.inertias[joint_id]
        chain.append(ChainJoint(
            name=str(model.names[joint_id]),
            parent=int(model.parents[joint_id]) - 1,
            kind=kind,
            axis=axis,
            rotation=np.array(placement.rotation, dtype=float),
            translation=np.array(placement.translation, dtype=float),
            mass=float(inertia.mass),
            center_of_mass=np.array(inertia.lever, dtype=float),
            rotational_inertia=np.array(inertia.inertia, dtype=float),
            armature=float(model.armature[model.joints[joint_id].idx_v]),
        ))
    return tuple(chain)


_INERTIA_ENTRIES = (("x", "x", 0, 0), ("x", "y", 0, 1), ("x", "z", 0, 2), ("y", "y", 1, 1), ("y", "z", 1, 2),
                    ("z", "z", 2, 2))


def path_knots(path: object) -> np.ndarray | None:
    """The s of the knots between which ``path`` is a cubic (a SplinePath's ``knots``), shape (K,); None
    for a path that does not say (a peer library then cannot be handed the same path)."""
    knots = getattr(path, "knots", None)
    return None if knots is None else np.array(knots, dtype=float)


def _numbers(values: np.ndarray) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _rpy(rotation: np.ndarray) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    return np.asarray(pin.rpy.matrixToRpy(rotation), dtype=float)


def urdf_text(model: pin.Model, name: str = "robot", rotor_inertia: bool = True) -> str:
    """The model as a URDF: one link per joint (``<name>_body``), joints at their placements.

    Parameters
    ----------
    model
        A model whose joints are all one-DOF revolute or prismatic.
    name
        The robot's name in the file.
    rotor_inertia
        Write each nonzero armature as a transmission whose actuator has Drake's
        ``drake:rotor_inertia`` (and ``drake:gear_ratio`` 1: the armature is already the
        reflected inertia); other URDF readers ignore the extension.

    Returns
    -------
    The URDF document. Joint position limits are left out (no dynamics uses them): revolute
    joints are written as ``continuous``, prismatic ones without a ``<limit>``.
    """
    chain = joint_chain(model)
    lines = ['<?xml version="1.0"?>', f'<robot name={quoteattr(name)} xmlns:drake="http://drake.mit.edu">',
             '  <link name="world"/>']
    links = [f"{joint.name}_body" for joint in chain]
    for joint, link in zip(chain, links):
        inertia = joint.rotational_inertia
        lines += [
            f"  <link name={quoteattr(link)}>",
            "    <inertial>",
            f'      <origin xyz="{_numbers(joint.center_of_mass)}" rpy="0 0 0"/>',
            f'      <mass value="{joint.mass!r}"/>',
            "      <inertia " + " ".join(f'i{a}{b}="{float(inertia[i, j])!r}"' for a, b, i, j in _INERTIA_ENTRIES)
            + "/>",
            "    </inertial>",
            "  </link>",
        ]
    for joint, link in zip(chain, links):
        parent = "world" if joint.parent < 0 else links[joint.parent]
        kind = "continuous" if joint.kind is JointKind.REVOLUTE else "prismatic"
        lines += [
            f"  <joint name={quoteattr(joint.name)} type={quoteattr(kind)}>",
            f"    <parent link={quoteattr(parent)}/>",
            f"    <child link={quoteattr(link)}/>",
            f'    <origin xyz="{_numbers(joint.translation)}" rpy="{_numbers(_rpy(joint.rotation))}"/>',
            f'    <axis xyz="{_numbers(joint.axis)}"/>',
        ]
        lines.append("  </joint>")
        if rotor_inertia and joint.armature != 0.0:
            lines += [
                f"  <transmission name={quoteattr(joint.name + '_transmission')}>",
                "    <type>transmission_interface/SimpleTransmission</type>",
                f"    <joint name={quoteattr(joint.name)}>"
                "<hardwareInterface>EffortJointInterface</hardwareInterface></joint>",
                f"    <actuator name={quoteattr(joint.name + '_drive')}>",
                f'      <drake:rotor_inertia value="{joint.armature!r}"/>',
                '      <drake:gear_ratio value="1.0"/>',
                "    </actuator>",
                "  </transmission>",
            ]
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
