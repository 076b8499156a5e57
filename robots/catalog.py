"""The catalog of named robots: analytic built-ins and arms from example-robot-data.

A registry (name -> loader), so a new robot is one entry, not another branch.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from typing import TypedDict

import numpy as np
import pinocchio as pin

from toppbench.robots import builtin


@dataclass(frozen=True)
class CatalogEntry:
    name: str
    description: str
    load: Callable[[], pin.Model]
    source: str
    """Where the model comes from: the URDF inside example-robot-data, or the builder in code."""


def _builtin(name: str, description: str, load: Callable[[], pin.Model]) -> CatalogEntry:
    return CatalogEntry(name, description, load, f"in code: toppbench.robots.builtin.{load.__name__}")


def _example_robot(name: str, description: str, locked_joints: tuple[str, ...] = (),
                   loader: str | None = None) -> CatalogEntry:
    """An example-robot-data arm, with the named joints locked at neutral, fixed base.

    The model is the one ``example_robot_data.load(name).model`` gives (its URDF, and its SRDF's
    reference configurations and rotor armature), built without the collision and visual meshes
    that loader also reads: those take seconds per robot and the dynamics never use them
    (tests/test_robots checks the two models equal). ``loader`` names the loader class when it is
    not ``ROBOTS[name]`` (example-robot-data 4.x maps ``ur3`` to the UR5's loader). The base is
    fixed even where the loader adds a free flyer (``so101``): these are arms bolted to a table.
    """
    path, urdf_subpath, urdf_filename = _URDFS[name]

    def load() -> pin.Model:
        from os.path import join

        from example_robot_data import robots_loader  # only when used

        robot = getattr(robots_loader, loader) if loader else robots_loader.ROBOTS[name]
        urdf = join(robot.path, robot.urdf_subpath, robot.urdf_filename)
        root = robots_loader.getModelPath(urdf)
        model = pin.buildModelFromUrdf(join(root, urdf))
        if robot.srdf_filename:
            robots_loader.readParamsFromSrdf(model, join(root, robot.path, robot.srdf_subpath, robot.srdf_filename),
                                             False, robot.has_rotor_parameters, None)
        if locked_joints:
            ids = [model.getJointId(joint) for joint in locked_joints]
            model = pin.buildReducedModel(model, ids, pin.neutral(model))
        return model

    return CatalogEntry(name, description, load, f"example-robot-data {path}/{urdf_subpath}/{urdf_filename}")


# Each example-robot-data arm's URDF (package folder, subfolder, file), for its `source` without
# importing the package; tests/test_robots checks each against the loader's.
_URDFS = {
    "asr_twodof": ("asr_twodof_description", "urdf", "TwoDofs.urdf"),
    "bravo7_no_ee": ("bravo7_description", "urdf", "bravo7_no_ee.urdf"),
    "kinova": ("kinova_description", "robots", "kinova.urdf"),
    "panda": ("panda_description", "urdf", "panda.urdf"),
    "so101": ("so_arm_description", "urdf", "so101.urdf"),
    "talos_arm": ("talos_data", "robots", "talos_left_arm.urdf"),
    "ur10": ("ur_description", "urdf", "ur10_robot.urdf"),
    "ur3": ("ur_description", "urdf", "ur3_robot.urdf"),
    "ur5": ("ur_description", "urdf", "ur5_robot.urdf"),
    "xarm7": ("xarm_description", "urdf", "xarm7.urdf"),
    "z1": ("z1_description", "urdf", "z1.urdf"),
}


CATALOG: dict[str, CatalogEntry] = {
    entry.name: entry
    for entry in (
        _builtin("point_mass", "1 prismatic joint, no gravity (closed-form optimum)", builtin.point_mass),
        _builtin("pendulum", "1 revolute joint under gravity", builtin.pendulum),
        _builtin("planar_2r", "2 revolute joints in a vertical plane", builtin.planar_2r),
        _example_robot("asr_twodof", "ASR two-DOF planar arm"),
        _example_robot("ur3", "Universal Robots UR3", loader="UR3Loader"),
        _example_robot("ur5", "Universal Robots UR5"),
        _example_robot("ur10", "Universal Robots UR10"),
        _example_robot("panda", "Franka Panda, 7 arm joints (fingers locked)",
                       ("panda_finger_joint1", "panda_finger_joint2")),
        _example_robot("z1", "Unitree Z1, 6 arm joints (gripper locked)", ("jointGripper",)),
        _example_robot("xarm7", "UFactory xArm 7"),
        _example_robot("so101", "SO-ARM101, 5 arm joints (gripper locked)", ("gripper",)),
        _example_robot("kinova", "Kinova Jaco j2s6s200, 6 joints (1, 4, 6 continuous)"),
        _example_robot("bravo7_no_ee", "Blueprint Lab Reach Bravo 7, 6 joints (1, 4, 6 continuous; "
                                       "no effort or velocity limit in the URDF for those: give torque_limit)"),
        _example_robot("talos_arm", "PAL TALOS left arm, 6 arm joints (gripper locked)", ("gripper_left_joint",)),
    )
}


def robot_names() -> list[str]:
    return sorted(CATALOG)


@cache
def _cached_model(name: str) -> pin.Model:
    return CATALOG[name].load()


def load_model(name: str) -> pin.Model:
    """A fresh copy of the named robot's Pinocchio model.

    Raises
    ------
    KeyError
        With the valid names, if ``name`` is not in the catalog.
    """
    if name not in CATALOG:
        raise KeyError(f"unknown robot {name!r}; valid names: {', '.join(robot_names())}")
    return pin.Model(_cached_model(name))


class RobotRow(TypedDict):
    """One catalog robot as :func:`describe` gives it."""

    name: str
    dof: int
    continuous_joints: int
    torque_limit: list[float]
    velocity_limit: list[float]
    description: str
    source: str


def describe() -> list[RobotRow]:
    """One row per catalog robot: name, dof, continuous joints, limits (inf: none in the model),
    description, source."""
    rows: list[RobotRow] = []
    for name in robot_names():
        model = _cached_model(name)  # read only: no copy
        rows.append(
            {
                "name": name,
                "dof": int(model.nv),
                "continuous_joints": int(model.nq - model.nv),
                "torque_limit": np.asarray(model.effortLimit, dtype=float).tolist(),
                "velocity_limit": np.asarray(model.velocityLimit, dtype=float).tolist(),
                "description": CATALOG[name].description,
                "source": CATALOG[name].source,
            }
        )
    return rows
