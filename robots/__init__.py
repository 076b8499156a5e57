"""The physical problem: robots with drives, the catalog, URDF loading, paths, path problems."""

from toppbench.robots.path import Path, SplinePath, random_waypoints
from toppbench.robots.problem import PathDynamics, PathProblem
from toppbench.robots.robot import Robot, with_drives

__all__ = [
    "Path",
    "PathDynamics",
    "PathProblem",
    "Robot",
    "SplinePath",
    "random_waypoints",
    "with_drives",
]
