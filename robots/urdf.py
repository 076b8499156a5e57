"""Robots from a user's URDF file."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pinocchio as pin

from toppbench.robots.configuration import check_joints

MAX_URDF_BYTES = 16 * 2**20
"""Largest URDF file read (a robot arm's is a few kB to a few hundred kB)."""
MAX_LINK_MASS = 1e6
"""Largest link mass accepted (kg): beyond any arm, and small enough that the mass matrix of a
robot mixing such links with light ones stays well conditioned enough to be solved."""
MAX_LINK_INERTIA = 1e6
"""Largest magnitude of a link's inertia tensor entry accepted (kg·m²)."""

# (element path under robot, attribute, how many numbers it holds); every such attribute that is
# present must be finite numbers: the URDF parser reads text that is not a number as 0, which
# would make a link silently massless or a joint silently unlimited.
_NUMBERS = (
    ("link/inertial/origin", "xyz", 3), ("link/inertial/origin", "rpy", 3), ("link/inertial/mass", "value", 1),
    *(("link/inertial/inertia", name, 1) for name in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")),
    ("joint/origin", "xyz", 3), ("joint/origin", "rpy", 3), ("joint/axis", "xyz", 3),
    *(("joint/limit", name, 1) for name in ("lower", "upper", "effort", "velocity")),
    ("joint/dynamics", "damping", 1), ("joint/dynamics", "friction", 1),
)


def _field(root: ElementTree.Element, element: ElementTree.Element, where: str, attribute: str) -> str:
    """``link 'arm' <inertial/mass value>``: the attribute, its element and the link or joint
    holding it (a search, made only for a message)."""
    tag, inner = where.split("/", 1)
    owner = next((o for o in root.iter(tag) if any(e is element for e in o.iter())), None)
    name = f"{tag} {owner.get('name', '?')!r}" if owner is not None else tag
    return f"{name} <{inner} {attribute}>"


def check_urdf_numbers(path: str | Path) -> None:
    """Refuse a URDF whose numeric attributes are not finite numbers, or whose link masses or
    inertias are negative or out of bounds (:data:`MAX_LINK_MASS`, :data:`MAX_LINK_INERTIA`).

    Raises
    ------
    ValueError
        One line naming the link or joint, the element and attribute, and what was expected.
    """
    path = Path(path)
    if path.stat().st_size > MAX_URDF_BYTES:
        raise ValueError(f"{path}: {path.stat().st_size} bytes, more than the {MAX_URDF_BYTES} a URDF may have")
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as error:
        raise ValueError(f"cannot parse URDF {path}: {error}") from None
    for where, attribute, count in _NUMBERS:
        for element in root.iterfind(where):
            text = element.get(attribute)
            if text is None:
                continue
            try:
                values = [float(part) for part in text.split()]
            except ValueError:
                values = []
            if len(values) != count or not all(math.isfinite(v) for v in values):
                noun = "a finite number" if count == 1 else f"{count} finite numbers"
                raise ValueError(f"{_field(root, element, where, attribute)}: expected {noun}, got {text!r}")
            if where.endswith("mass") and not 0.0 <= values[0] <= MAX_LINK_MASS:
                raise ValueError(f"{_field(root, element, where, attribute)}: expected a mass from 0 to "
                                 f"{MAX_LINK_MASS:g} kg, got {values[0]:g}")
            if where.endswith("inertia") and abs(values[0]) > MAX_LINK_INERTIA:
                raise ValueError(f"{_field(root, element, where, attribute)}: expected an inertia of magnitude "
                                 f"at most {MAX_LINK_INERTIA:g} kg·m², "
                                 f"got {values[0]:g}")
            if where.endswith("inertia") and attribute in ("ixx", "iyy", "izz") and values[0] < 0.0:
                raise ValueError(f"{_field(root, element, where, attribute)}: expected a principal moment >= 0, "
                                 f"got {values[0]:g}")


def load_urdf_model(path: str | Path) -> pin.Model:
    """Build a fixed-base Pinocchio model from a URDF file.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If Pinocchio cannot parse it, :func:`check_urdf_numbers` refuses it, or a joint is neither
        revolute, prismatic nor continuous (:func:`~toppbench.robots.configuration.check_joints`).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"URDF file not found: {path}")
    check_urdf_numbers(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except (RuntimeError, ValueError) as error:
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(f"cannot parse URDF {path}: {first_line}") from error
    check_joints(model)
    return model
