"""Which limits bind at the optimum: how the sweeps' acceleration limit was chosen.

For each acceleration fraction F (``toppbench sweep --acceleration-limit F``), solve the first
``--paths`` random paths per robot with URDF velocity limits and that acceleration limit, and
count the paths on which the verified optimum touches the joint velocity limit (some joint
reaches ``BIND`` of its limit) and the joint acceleration limit. Run from the repository root::

    OMP_NUM_THREADS=1 .venv/bin/python results/sweeps/binding.py --paths 10 --fractions 0.1,0.2,0.3,0.5

The method is toppra on a 1000-interval grid (it answers every one of these problems; its
profile is within a grid step of the optimum, so a limit that binds reads ≥ 0.98 of itself).
"""

from __future__ import annotations

import argparse

import numpy as np

from toppbench.api import Trajectory, solve
from toppbench.problem_file import problem_from_mapping
from toppbench.sweep import RANGE_FRACTION, RANDOM_WAYPOINTS, SweepOptions, VelocityLimit, robot_table

BIND = 0.98
SAMPLES = 4000


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--paths", type=int, default=10)
    parser.add_argument("--robots", default="ur5,panda")
    parser.add_argument("--fractions", default="0.1,0.2,0.3,0.5")
    args = parser.parse_args()
    robots = tuple(args.robots.split(","))
    print("fraction robot paths verified velocity_binds acceleration_binds both_bind torque_binds")
    for fraction in (float(f) for f in args.fractions.split(",")):
        options = SweepOptions(robots, args.paths, velocity_limit=VelocityLimit.URDF, acceleration_fraction=fraction)
        for robot in robots:
            counts = np.zeros(5, dtype=int)
            for seed in range(args.paths):
                problem = problem_from_mapping({"robot": robot_table(robot, options), "path": {"random": {
                    "seed": seed, "waypoints": RANDOM_WAYPOINTS, "range_fraction": RANGE_FRACTION}}})
                result = solve(problem, "toppra", grid=1000)
                if not result.verified:
                    continue
                trajectory = Trajectory(problem, result.solution.profile)
                joint = trajectory.eval(np.linspace(0.0, trajectory.duration, SAMPLES))
                velocity = np.max(np.abs(joint.dq) / problem.robot.velocity_limit) >= BIND
                acceleration = np.max(np.abs(joint.ddq) / problem.robot.acceleration_limit) >= BIND
                torque = np.max(np.abs(joint.tau) / problem.torque_limit) >= BIND
                counts += [1, velocity, acceleration, velocity and acceleration, torque]
            print(f"{fraction:g} {robot} {args.paths} " + " ".join(str(c) for c in counts), flush=True)


if __name__ == "__main__":
    main()
