"""The catalog of named robots: analytic built-ins and arms from example-robot-data.

A registry (name -> loader), so a new robot is one entry, not another branch.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Callable

import numpy as np
import pinocchio as pin

from toppbench.robots import builtin


@dataclass(frozen=True)
class CatalogEntry:
    name: str
    description: str
    load: Callable[[], pin.Model]


def _example_robot(name: str, locked_joints: tuple[str, ...] = ()) -> Callable[[], pin.Model]:
    """Loader for an example-robot-data arm, with the named joints locked at neutral."""

    def load() -> pin.Model:
        import example_robot_data  # heavy; only when such a robot is used

        model = example_robot_data.load(name).model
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
            "z1", "example-robot-data Unitree Z1, 6 arm joints (gripper locked)", _example_robot("z1", ("jointGripper",))
        ),
    )
}


def robot_names() -> list[str]:
    return sorted(CATALOG)


@lru_cache(maxsize=None)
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


def describe() -> list[dict[str, object]]:
    """One row per catalog robot: name, dof, torque limits, description."""
    rows = []
    for name in robot_names():
        model = load_model(name)
        rows.append(
            {
                "name": name,
                "dof": int(model.nv),
                "torque_limit": np.asarray(model.effortLimit, dtype=float).tolist(),
                "description": CATALOG[name].description,
            }
        )
    return rows
