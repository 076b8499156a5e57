"""Export of a solution as a joint trajectory sampled uniformly in time (CSV)."""

from __future__ import annotations

import math
import os

import numpy as np
import pandas as pd

from toppbench.methods.solution import Profile
from toppbench.robots.problem import PathProblem
from toppbench.verify import JointTrajectory, joint_trajectory

MAX_ROWS = 1_000_000
"""Largest trajectory CSV (rows): a smaller time step is refused, not written."""

CHUNK_ROWS = 50_000
"""Rows computed and written at once, so memory does not grow with the file."""


class TooManyRows(ValueError):
    """The time step would give more than :data:`MAX_ROWS` rows."""


def row_count(profile: Profile, dt: float) -> int:
    """Rows of the trajectory at step ``dt``: from 0 to the duration, both ends included.

    Raises
    ------
    TooManyRows
        Above :data:`MAX_ROWS`, naming the smallest step that fits.
    """
    duration = profile.time_law().duration
    rows = duration / dt + 1
    if not math.isfinite(rows) or rows > MAX_ROWS:
        raise TooManyRows(f"{dt:g} s gives {rows:.3g} rows for a {duration:.6g} s motion; at most {MAX_ROWS} "
                          f"(a step >= {duration / (MAX_ROWS - 1):.3g} s)")
    return max(int(math.ceil(duration / dt)) + 1, 2)


def sample_trajectory(problem: PathProblem, profile: Profile, dt: float = 1e-3) -> JointTrajectory:
    """The profile's time law at step ``dt`` from 0 to the duration, both ends included (at most :data:`MAX_ROWS`)."""
    law = profile.time_law()
    return joint_trajectory(problem, law, law.uniform_times(count=row_count(profile, dt)))


def trajectory_frame(problem: PathProblem, trajectory: JointTrajectory) -> pd.DataFrame:
    """Columns ``t, s, sd, sdd``, then ``q_<joint>`` for every joint, then ``dq_``, ``ddq_``, ``tau_``."""
    columns: dict[str, np.ndarray] = {
        "t": trajectory.t,
        "s": trajectory.s,
        "sd": trajectory.path_velocity,
        "sdd": trajectory.path_acceleration,
    }
    names = problem.robot.joint_names
    for prefix, values in (("q", trajectory.q), ("dq", trajectory.dq), ("ddq", trajectory.ddq),
                           ("tau", trajectory.tau)):
        for j, joint in enumerate(names):
            columns[f"{prefix}_{joint}"] = values[:, j]
    return pd.DataFrame(columns)


def write_trajectory_csv(problem: PathProblem, profile: Profile, file: str | os.PathLike[str],
                         dt: float = 1e-3) -> int:
    """Write the trajectory CSV (no index column); returns the number of rows.

    Raises
    ------
    TooManyRows
        Before writing anything, if ``dt`` would give more than :data:`MAX_ROWS` rows.
    ValueError
        If ``file`` is not a path (a str or os.PathLike; an integer would be taken by
        ``open`` as a file descriptor, e.g. standard output, and closed).
    """
    if not isinstance(file, (str, os.PathLike)):
        raise ValueError(f"file: expected a path (str or os.PathLike), got {type(file).__name__} {file!r:.60}")
    law = profile.time_law()
    times = law.uniform_times(count=row_count(profile, dt))
    with open(file, "w", newline="") as handle:
        for first in range(0, times.size, CHUNK_ROWS):
            frame = trajectory_frame(problem, joint_trajectory(problem, law, times[first:first + CHUNK_ROWS]))
            frame.to_csv(handle, index=False, header=first == 0, float_format="%.12g")
    return int(times.size)
