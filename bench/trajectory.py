"""Export of a solution as a joint trajectory sampled uniformly in time (CSV)."""

from __future__ import annotations

from pathlib import Path as FilePath

import numpy as np
import pandas as pd

from toppbench.verify import JointTrajectory, joint_trajectory
from toppbench.methods.solution import Profile
from toppbench.robots.problem import PathProblem


def sample_trajectory(problem: PathProblem, profile: Profile, dt: float = 1e-3) -> JointTrajectory:
    """The profile's time law at step ``dt`` from 0 to the duration, both ends included."""
    law = profile.time_law()
    return joint_trajectory(problem, law, law.uniform_times(dt=dt))


def trajectory_frame(problem: PathProblem, trajectory: JointTrajectory) -> pd.DataFrame:
    """Columns ``t, s, sd, sdd``, then ``q_<joint>`` for every joint, then ``dq_``, ``ddq_``, ``tau_``."""
    columns: dict[str, np.ndarray] = {
        "t": trajectory.t,
        "s": trajectory.s,
        "sd": trajectory.path_velocity,
        "sdd": trajectory.path_acceleration,
    }
    names = problem.robot.joint_names
    for prefix, values in (("q", trajectory.q), ("dq", trajectory.dq), ("ddq", trajectory.ddq), ("tau", trajectory.tau)):
        for j, joint in enumerate(names):
            columns[f"{prefix}_{joint}"] = values[:, j]
    return pd.DataFrame(columns)


def write_trajectory_csv(problem: PathProblem, profile: Profile, file: str | FilePath, dt: float = 1e-3) -> int:
    """Write the trajectory CSV (no index column); returns the number of rows."""
    frame = trajectory_frame(problem, sample_trajectory(problem, profile, dt))
    frame.to_csv(file, index=False, float_format="%.12g")
    return len(frame)
