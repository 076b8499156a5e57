"""The catalog's example-robot-data arms: built from their URDF and SRDF alone, the same models."""

import numpy as np
import pinocchio as pin
import pytest

from toppbench.robots import with_drives
from toppbench.robots.catalog import CATALOG, describe, load_model

LOCKED = {"panda": ("panda_finger_joint1", "panda_finger_joint2"), "z1": ("jointGripper",), "so101": ("gripper",),
          "talos_arm": ("gripper_left_joint",)}
EXAMPLE_ROBOTS = ["asr_twodof", "bravo7_no_ee", "kinova", "panda", "so101", "talos_arm", "ur10", "ur3", "ur5", "xarm7",
                  "z1"]


def _reference_loader(name: str):
    """example-robot-data's loader of ``name``, with a fixed base: ``ROBOTS["ur3"]`` is the UR5's loader in
    example-robot-data 4.x (so ``load("ur3")`` gives a UR5), and so101's loader adds a free flyer."""
    from example_robot_data import robots_loader

    loader = robots_loader.UR3Loader if name == "ur3" else robots_loader.ROBOTS[name]
    return type(f"Fixed{loader.__name__}", (loader,), {"free_flyer": False}) if loader.free_flyer else loader


@pytest.mark.parametrize("name", EXAMPLE_ROBOTS)
def test_model_is_the_one_example_robot_data_loads(name):
    # example_robot_data's loader also reads the collision and visual meshes (seconds per robot);
    # the catalog skips them, and its model must equal that loader's in every field.
    loader = _reference_loader(name)()
    reference = loader.robot.model
    if name in LOCKED:
        ids = [reference.getJointId(joint) for joint in LOCKED[name]]
        reference = pin.buildReducedModel(reference, ids, pin.neutral(reference))
    assert load_model(name) == reference
    assert loader.robot.urdf.endswith(CATALOG[name].source.removeprefix("example-robot-data "))


def test_example_robot_data_ur3_is_the_ur5():
    """Why the catalog's ur3 names its loader: the package's own ``ur3`` entry loads the UR5's URDF."""
    from example_robot_data import robots_loader

    assert robots_loader.ROBOTS["ur3"].urdf_filename == "ur5_robot.urdf"
    assert load_model("ur3").nv == 6 and load_model("ur3") != load_model("ur5")


def test_every_catalog_robot_makes_a_robot_with_its_limits():
    rows = {row["name"]: row for row in describe()}
    assert sorted(rows) == sorted(CATALOG)
    for name, row in rows.items():
        model = load_model(name)
        robot = with_drives(name, model)
        assert robot.dof == row["dof"] == len(row["torque_limit"]) == len(row["velocity_limit"])
        assert np.array_equal(robot.torque_limit, model.effortLimit)
        assert row["continuous_joints"] == int(np.count_nonzero(robot.continuous_joints))
        assert row["source"].startswith("example-robot-data " if name in EXAMPLE_ROBOTS else "in code: ")
    assert {name: row["continuous_joints"] for name, row in rows.items() if row["continuous_joints"]} == {
        "bravo7_no_ee": 3, "kinova": 3}
    # bravo7's URDF gives its continuous joints no <limit>: the catalog says so (inf), it invents none.
    bravo = rows["bravo7_no_ee"]
    assert [np.isinf(value) for value in bravo["torque_limit"]] == [True, False, False, True, False, True]
    assert "give torque_limit" in bravo["description"]
