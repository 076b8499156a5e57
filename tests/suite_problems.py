"""Problems the method tests share: default-suite problems by name, and the pendulum swing."""

import numpy as np

from toppbench.case import problem_of
from toppbench.robots import PathProblem, SplinePath, with_drives
from toppbench.robots.catalog import load_model
from toppbench.suite import load_suite

SUITE = {p.name: p for p in load_suite("default").problems}


def suite_problem(name):
    """The default suite's problem ``name``, rebuilt as a worker rebuilds it."""
    entry = SUITE[name]
    return problem_of({"problem": name, "spec": entry.spec, "base_dir": entry.base_dir})


def pendulum(**drives):
    """The pendulum's swing from -1 to 1 rad, with ``drives`` (armature, friction, ...)."""
    return PathProblem("pendulum", with_drives("pendulum", load_model("pendulum"), **drives),
                       SplinePath(np.array([[-1.0], [1.0]])))
