"""The catalog's example-robot-data arms: built from their URDF and SRDF alone, the same models."""

import pinocchio as pin
import pytest

from toppbench.robots.catalog import CATALOG, load_model

LOCKED = {"panda": ("panda_finger_joint1", "panda_finger_joint2"), "z1": ("jointGripper",)}


@pytest.mark.parametrize("name", ["asr_twodof", "ur5", "ur10", "panda", "z1"])
def test_model_is_the_one_example_robot_data_loads(name):
    # example_robot_data.load also reads the collision and visual meshes (seconds per robot);
    # the catalog skips them, and its model must equal that loader's in every field.
    import example_robot_data

    reference = example_robot_data.load(name).model
    if name in LOCKED:
        ids = [reference.getJointId(joint) for joint in LOCKED[name]]
        reference = pin.buildReducedModel(reference, ids, pin.neutral(reference))
    assert load_model(name) == reference
    assert name in CATALOG
