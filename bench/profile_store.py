"""Each case's phase profile, stored next to its row so figures never solve again.

One compressed ``.npz`` per case (repeat 0 only): ``<results>/<suite>/profiles/<problem>__<method>__<grid>.npz``
(grid ``-`` for integration methods; names as :func:`toppbench.names.file_stem` makes them), holding the knots only:

* ``kind``: ``"constant"`` (:class:`PhaseProfile`) or ``"smooth"`` (:class:`SmoothPhaseProfile`);
* ``s``, ``path_velocity``: shape (K,);
* ``path_acceleration_start``, ``path_acceleration_end``: shape (K-1,), smooth profiles only;
* ``switch_s``, ``switch_path_velocity``: shape (P,), the switching points a method reports
  (empty when it reports none);
* ``knot_count``: the profile's own number of knots K.

A profile of more than :data:`MAX_STORED_KNOTS` knots (the switching methods' adaptive profiles
reach 10⁵–10⁶, 12 MB a case) is stored thinned to about that many (:func:`stored_knots`: spread
in time and in s, and the knots around its largest s̈ jumps), which is plenty to draw it; the row's numbers (duration,
verdict, feasible duration) always come from the full profile.

In the worker, :func:`profile_record` packs these arrays into the result row under
:data:`PROFILE_KEY`; the runner pops them and writes the file with :func:`save_case_profile`
(the CSV never sees them).
"""

from __future__ import annotations

import os
import stat
import zipfile
import zlib
from collections.abc import Mapping, MutableMapping
from pathlib import Path as FilePath
from typing import Any

import numpy as np

from toppbench.methods.solution import PhaseProfile, Profile, SmoothPhaseProfile, Solution
from toppbench.names import file_stem

MAX_STORED_KNOTS = 5000
"""At most this many knots are stored per case (see the module doc)."""
PROFILE_KEY = "profile_arrays"
"""The row key that carries a case's profile arrays from the worker to the runner."""
DIRECTORY = "profiles"
MAX_PROFILE_BYTES = 64_000_000
"""Largest profile file read back, on disk or unpacked (a stored profile of MAX_STORED_KNOTS
knots is about 0.3 MB)."""


def stored_knots(profile: Profile, limit: int = MAX_STORED_KNOTS) -> np.ndarray:
    """Indices of the knots of ``profile`` kept: all when there are at most ``limit``; else both
    ends and, of ``limit``, 40 % evenly spread in time, 30 % evenly spread in s and 30 % the
    knots with the largest s̈ jumps, each with its neighbours (so corners stay corners).
    Shape (<= limit + 2,), increasing.

    On a 658 432-knot switching-robust profile (planar_2r with velocity limits) this keeps
    3797 knots whose duration is within 6e-7 of the full one (by index alone: 1.4e-3).
    """
    count = profile.s.size
    if count <= limit:
        return np.arange(count)
    parts = [np.array([0, count - 1]), np.searchsorted(profile.s, np.linspace(0.0, 1.0, int(0.3 * limit)))]
    try:
        law = profile.time_law()
    except ValueError:  # no time law (at rest on an interval): spread in s only
        parts.append(np.searchsorted(profile.s, np.linspace(0.0, 1.0, int(0.7 * limit))))
    else:
        parts.append(np.searchsorted(law.knot_times, np.linspace(0.0, law.duration, int(0.4 * limit))))
        corners = np.argsort(-_acceleration_jumps(profile, law), kind="stable")[: int(0.1 * limit)]
        parts.append(np.concatenate((corners - 1, corners, corners + 1)))
    return np.unique(np.clip(np.concatenate(parts), 0, count - 1))


def _acceleration_jumps(profile: Profile, law) -> np.ndarray:
    """|s̈ after − s̈ before| at each knot, shape (K,), 0 at the ends."""
    if isinstance(profile, SmoothPhaseProfile):
        before, after = profile.path_acceleration_end, profile.path_acceleration_start
    else:
        before = after = law.path_acceleration
    jumps = np.zeros(profile.s.size)
    jumps[1:-1] = np.abs(after[1:] - before[:-1])
    return jumps


def profile_arrays(profile: Profile, switching_points: np.ndarray | None = None,
                   limit: int = MAX_STORED_KNOTS) -> dict[str, np.ndarray]:
    """The arrays that rebuild ``profile`` (thinned to ``limit`` knots, see the module doc);
    ``switching_points`` shape (P, 2)."""
    points = np.zeros((0, 2)) if switching_points is None else np.asarray(switching_points, dtype=float).reshape(-1, 2)
    keep = stored_knots(profile, limit)
    arrays = {"s": np.asarray(profile.s)[keep], "path_velocity": np.asarray(profile.path_velocity)[keep],
              "switch_s": points[:, 0], "switch_path_velocity": points[:, 1], "knot_count": np.array(profile.s.size)}
    if isinstance(profile, SmoothPhaseProfile):
        # Interval i of the thinned profile spans the original intervals keep[i] .. keep[i+1]-1:
        # its one-sided s̈ are those at its two ends.
        arrays.update(kind=np.array("smooth"),
                      path_acceleration_start=np.asarray(profile.path_acceleration_start)[keep[:-1]],
                      path_acceleration_end=np.asarray(profile.path_acceleration_end)[keep[1:] - 1])
    else:
        arrays["kind"] = np.array("constant")
    return arrays


def switching_points(details: Mapping[str, Any]) -> np.ndarray:
    """The (s, ṡ) switching points in a method's details, shape (P, 2) (``switching_point`` or
    ``switching_points`` entries with ``s`` and ``path_velocity``)."""
    points = list(details.get("switching_points", []) or [])
    if isinstance(details.get("switching_point"), Mapping):
        points.append(details["switching_point"])
    rows = [(float(p["s"]), float(p["path_velocity"])) for p in points
            if isinstance(p, Mapping) and "s" in p and "path_velocity" in p]
    return np.array(rows, dtype=float).reshape(-1, 2)


def profile_record(solution: Solution) -> dict[str, np.ndarray] | None:
    """The arrays to store for a method's answer, None when it has no profile."""
    if solution.profile is None:
        return None
    return profile_arrays(solution.profile, switching_points(solution.details or {}))


def profile_from_arrays(arrays: Mapping[str, np.ndarray]) -> Profile:
    """Rebuild the profile stored by :func:`profile_arrays`."""
    if str(arrays["kind"]) == "smooth":
        return SmoothPhaseProfile(arrays["s"], arrays["path_velocity"], arrays["path_acceleration_start"],
                                  arrays["path_acceleration_end"])
    return PhaseProfile(arrays["s"], arrays["path_velocity"])


def profile_file(directory: FilePath | str, problem: str, method: str, grid: str) -> FilePath:
    """Where the profile of (problem, method, grid) lives under a suite's results directory.

    One file per case: each part is :func:`toppbench.names.file_stem` of its name (one stem
    per name), and a method name holds no ``_`` (:data:`toppbench.methods.base.METHOD_NAME`),
    so the ``__`` before it separates it from the problem's stem.
    """
    grid_stem = file_stem(grid) if grid else "-"
    return FilePath(directory) / DIRECTORY / f"{file_stem(problem)}__{file_stem(method)}__{grid_stem}.npz"


def save_case_profile(directory: FilePath | str, row: MutableMapping[str, Any]) -> FilePath | None:
    """Pop the profile arrays off ``row`` and write them (repeat 0 only); a case without a
    profile removes any stale file of the same case. Returns the file written, if any."""
    arrays = row.pop(PROFILE_KEY, None)
    if int(row.get("repeat") or 0) != 0:
        return None
    grid = "" if row.get("grid") is None else str(row["grid"])
    file = profile_file(directory, str(row["problem"]), str(row["method"]), grid)
    if arrays is None:
        file.unlink(missing_ok=True)
        return None
    file.parent.mkdir(parents=True, exist_ok=True)
    temporary = file.with_name(file.name + ".tmp.npz")
    np.savez_compressed(temporary, **arrays)
    os.replace(temporary, file)
    return file


class ProfileFileError(ValueError):
    """A stored profile file that cannot be read back (the message says why, in one line)."""


def _read_profile_file(file: FilePath) -> dict[str, np.ndarray]:
    """The arrays of a profile file, checked before anything is loaded: a regular file (not a
    link, FIFO or device, which could point anywhere or block), at most
    :data:`MAX_PROFILE_BYTES` on disk and unpacked, no pickled objects, every key there."""
    try:
        status = os.lstat(file)
    except OSError as error:
        raise ProfileFileError(f"cannot read it ({error.strerror or error})") from None
    if not stat.S_ISREG(status.st_mode):
        kind = "a symbolic link" if stat.S_ISLNK(status.st_mode) else "not a regular file"
        raise ProfileFileError(f"{kind}; profiles are regular files written by 'toppbench run'")
    if status.st_size > MAX_PROFILE_BYTES:
        raise ProfileFileError(f"{status.st_size} bytes, more than a stored profile's {MAX_PROFILE_BYTES}")
    try:
        with zipfile.ZipFile(file) as archive:
            unpacked = sum(info.file_size for info in archive.infolist())
        if unpacked > MAX_PROFILE_BYTES:
            raise ProfileFileError(f"unpacks to {unpacked} bytes, more than a stored profile's {MAX_PROFILE_BYTES}")
        with np.load(file, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except ProfileFileError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        raise ProfileFileError(f"not a readable profile file ({type(error).__name__}: {error})") from None
    required = ("kind", "s", "path_velocity", "switch_s", "switch_path_velocity")
    missing = [key for key in required if key not in arrays]
    if str(arrays.get("kind")) == "smooth":
        missing += [key for key in ("path_acceleration_start", "path_acceleration_end") if key not in arrays]
    if missing:
        raise ProfileFileError(f"missing the arrays {', '.join(missing)}")
    return arrays


def load_case_profile(directory: FilePath | str, problem: str, method: str,
                      grid: str) -> tuple[Profile, np.ndarray] | None:
    """The stored profile and switching points, shape (P, 2), of one case; None if not stored.

    Raises
    ------
    ProfileFileError
        The file is there but is not a profile this module wrote (one line saying why).
    """
    file = profile_file(directory, problem, method, grid)
    if not os.path.lexists(file):
        return None
    arrays = _read_profile_file(file)
    try:
        points = np.stack((np.asarray(arrays["switch_s"], dtype=float).reshape(-1),
                           np.asarray(arrays["switch_path_velocity"], dtype=float).reshape(-1)), axis=1)
        profile = profile_from_arrays(arrays)
    except (TypeError, ValueError) as error:  # wrong shapes or dtypes; a profile its constructor refuses
        raise ProfileFileError(f"not a valid profile ({error})") from None
    return profile, points
