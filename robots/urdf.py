"""Robots from a user's URDF file."""

from __future__ import annotations

from pathlib import Path

import pinocchio as pin


def load_urdf_model(path: str | Path) -> pin.Model:
    """Build a fixed-base Pinocchio model from a URDF file.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If Pinocchio cannot parse it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"URDF file not found: {path}")
    try:
        return pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as error:
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(f"cannot parse URDF {path}: {first_line}") from error
