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


def _example_robot(name: str, locked_joints: tuple[str, ...] = ()) -> Callable[[], pin.Model]:
    """Loader for an example-robot-data arm, with the named joints locked at neutral.

    The model is the one ``example_robot_data.load(name).model`` gives (its URDF, and its SRDF's
    reference configurations and rotor armature), built without the collision and visual meshes
    that loader also reads: those take seconds per robot and the dynamics never use them
    (tests/test_robots checks the two models equal).
    """

    def load() -> pin.Model:
        from os.path import join

        from example_robot_data.robots_loader import ROBOTS, getModelPath, readParamsFromSrdf  # only when used

        loader = ROBOTS[name]
        urdf = join(loader.path, loader.urdf_subpath, loader.urdf_filename)
        root = getModelPath(urdf)
        model = pin.buildModelFromUrdf(join(root, urdf))
        if loader.srdf_filename:
            readParamsFromSrdf(model, join(root, loader.path, loader.srdf_subpath, loader.srdf_filename), False,
                               loader.has_rotor_parameters, None)
        if locked_joints:
            ids = [model.getJointId(joint) for joint in locked_joints]
            model = pin.buildReducedModel(model, ids, pin.neutral(model))
        return model

    return load


CATALOG: dict[str, CatalogEntry] = {
    entry.name: entry
    for entry in (
        CatalogEntry("point_mass", "1 prismatic joint, no gravity (closed-form optimum)", builtin.point_mass),
        CatalogEntry("pendulum", "1 revolute joint under gravity", builtin.pendulum),
        CatalogEntry("planar_2r", "2 revolute joints in a vertical plane", builtin.planar_2r),
        CatalogEntry("asr_twodof", "example-robot-data ASR two-DOF planar arm", _example_robot("asr_twodof")),
        CatalogEntry("ur5", "example-robot-data Universal Robots UR5", _example_robot("ur5")),
        CatalogEntry("ur10", "example-robot-data Universal Robots UR10", _example_robot("ur10")),
        CatalogEntry(
            "panda",
            "example-robot-data Franka Panda, 7 arm joints (fingers locked)",
            _example_robot("panda", ("panda_finger_joint1", "panda_finger_joint2")),
        ),
        CatalogEntry(
            "z1", "example-robot-data Unitree Z1, 6 arm joints (gripper locked)",
            _example_robot("z1", ("jointGripper",))
        ),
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
    torque_limit: list[float]
    description: str


def describe() -> list[RobotRow]:
    """One row per catalog robot: name, dof, torque limits, description."""
    rows: list[RobotRow] = []
    for name in robot_names():
        model = _cached_model(name)  # read only: no copy
        rows.append(
            {
                "name": name,
                "dof": int(model.nv),
                "torque_limit": np.asarray(model.effortLimit, dtype=float).tolist(),
                "description": CATALOG[name].description,
            }
        )
    return rows
