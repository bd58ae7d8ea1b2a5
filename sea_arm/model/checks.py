"""Model checks a URDF gets before sea-arm simulates it (``seaify``, ``attach``, ``sea-arm check``
and ``sea-arm robot init`` run the same ones).

- **Links without** ``<inertial>``: PyBullet gives such a link 1 kg and a unit-ish inertia,
  Pinocchio 0 kg. The estimator, which believes Pinocchio, then reads the missing weight as a
  person (an arm that sinks in compensation). The fix: give the link an ``<inertial>`` (a few
  grams for a frame-only link).
- **Mesh names that differ from a file only in case** (``.STL`` vs ``.stl``): PyBullet on Linux
  cannot load them. The fix: rename the file or the reference; the message names the file that
  exists.
- **PyBullet against the file**: each link's mass and principal moments as PyBullet loaded them
  (``URDF_USE_INERTIA_FROM_FILE``) against the URDF's own, link by link, above
  :data:`MISMATCH_SHARE` (PyBullet zeroes an inertia tensor that violates the triangle
  inequality, for one); and Pinocchio's total mass against the file's.
"""

from __future__ import annotations

import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import ModelCheckWarning

MISMATCH_SHARE = 0.01  # a mass or principal moment off by more than 1 % is reported
PYBULLET_DEFAULT = "PyBullet gives it 1 kg and a unit inertia, Pinocchio 0 kg"


def _moving_links(robot: ET.Element) -> set[str]:
    """The links with a movable joint between them and the root (what Pinocchio does not fold
    into the fixed base)."""
    parent = {}
    for joint in robot.iter("joint"):
        child, up = joint.find("child"), joint.find("parent")
        if child is not None and up is not None:
            parent[child.get("link")] = (up.get("link"), joint.get("type") != "fixed")
    moving = set()
    for link in parent:
        node, seen = link, set()
        while node in parent and node not in seen:
            seen.add(node)
            node, movable = parent[node]
            if movable:
                moving.add(link)
                break
    return moving


def inertial_less_links(urdf_path: str | Path) -> list[str]:
    """The links carried by a joint (not the fixed base) that have no ``<inertial>``."""
    robot = ET.parse(urdf_path).getroot()
    moving = _moving_links(robot)
    return [link.get("name") for link in robot.iter("link")
            if link.find("inertial") is None and link.get("name") in moving]  # fmt: skip


def case_match(path: Path) -> Path | None:
    """A file in ``path``'s folder whose name differs from ``path``'s only in case."""
    folder = path.parent
    if not folder.is_dir():
        return None
    wanted = path.name.lower()
    for entry in folder.iterdir():
        if entry.name.lower() == wanted and entry.name != path.name:
            return entry
    return None


def _file_inertias(robot: ET.Element) -> dict[str, tuple[float, np.ndarray]]:
    out = {}
    for link in robot.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass_el, tensor_el = inertial.find("mass"), inertial.find("inertia")
        mass = float(mass_el.get("value", 0.0)) if mass_el is not None else 0.0
        tensor = np.zeros((3, 3))
        if tensor_el is not None:
            v = {
                k: float(tensor_el.get(k, 0.0)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            }
            tensor = np.array([[v["ixx"], v["ixy"], v["ixz"]],
                               [v["ixy"], v["iyy"], v["iyz"]],
                               [v["ixz"], v["iyz"], v["izz"]]])  # fmt: skip
        out[link.get("name")] = (mass, np.sort(np.linalg.eigvalsh(tensor)))
    return out


def engine_mismatches(urdf_path: str | Path) -> list[str]:
    """One line per link whose PyBullet mass or principal moments differ from the file's by more
    than :data:`MISMATCH_SHARE`, and one if Pinocchio's total mass does."""
    import pinocchio as pin
    import pybullet as pb

    urdf_path = Path(urdf_path)
    robot = ET.parse(urdf_path).getroot()
    moving = _moving_links(robot)
    declared = _file_inertias(robot)
    out = []
    cid = pb.connect(pb.DIRECT)
    try:
        body = pb.loadURDF(str(urdf_path), useFixedBase=True,
                           flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)  # fmt: skip
        for j in range(pb.getNumJoints(body, physicsClientId=cid)):
            link = pb.getJointInfo(body, j, physicsClientId=cid)[12].decode()
            if link not in declared or link not in moving:
                continue
            mass, moments = declared[link]
            info = pb.getDynamicsInfo(body, j, physicsClientId=cid)
            pb_mass, pb_moments = info[0], np.sort(np.asarray(info[2]))
            scale = max(float(np.max(moments)), 1e-12)
            if abs(pb_mass - mass) > MISMATCH_SHARE * max(mass, 1e-9):
                out.append(f"link '{link}': PyBullet mass {pb_mass:.4g} kg, the file's {mass:.4g}")
            elif np.max(np.abs(pb_moments - moments)) > MISMATCH_SHARE * scale:
                out.append(
                    f"link '{link}': PyBullet principal moments "
                    f"{np.array2string(pb_moments, precision=3)} kg m^2, the file's "
                    f"{np.array2string(moments, precision=3)} (a tensor that violates the "
                    "triangle inequality is zeroed)"
                )
    finally:
        pb.disconnect(cid)
    model = pin.buildModelFromUrdf(str(urdf_path))
    pin_mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    file_mass = sum(m for name, (m, _) in declared.items() if name in moving)
    if abs(pin_mass - file_mass) > MISMATCH_SHARE * max(file_mass, 1e-9):
        out.append(f"Pinocchio's moving mass {pin_mass:.4g} kg, the file's {file_mass:.4g} kg")
    return out


def model_problems(urdf_path: str | Path) -> list[str]:
    """Every problem of the checks above, one line each, with its fix."""
    urdf_path = Path(urdf_path)
    problems = []
    missing = inertial_less_links(urdf_path)
    if missing:
        problems.append(
            f"{urdf_path.name}: {len(missing)} link(s) without <inertial>: "
            f"{', '.join(missing)}. {PYBULLET_DEFAULT}: the estimate would read the difference "
            "as a person. Fix: give each an <inertial> (its real mass, or a few grams for a "
            "frame-only link)"
        )
    robot = ET.parse(urdf_path).getroot()
    for element in list(robot.iter("mesh")):
        filename = element.get("filename", "")
        if not filename or "://" in filename:
            continue
        path = Path(filename) if Path(filename).is_absolute() else urdf_path.parent / filename
        if not path.is_file():
            other = case_match(path)
            if other is not None:
                problems.append(
                    f"{urdf_path.name}: mesh {filename} does not exist, but {other} does (the "
                    "names differ only in case; PyBullet on Linux will not find it). Fix: rename "
                    "the file or the reference"
                )
    if not problems or not missing:
        try:
            problems += [f"{urdf_path.name}: {line}" for line in engine_mismatches(urdf_path)]
        except pb_error():  # a URDF PyBullet cannot load as it is (package:// meshes that
            pass  # resolve only once seaify makes them absolute): the loader says so when used
    return problems


def pb_error() -> type:
    import pybullet as pb

    return pb.error


def warn_model_problems(urdf_path: str | Path, stacklevel: int = 3) -> list[str]:
    """:func:`model_problems`, each as a :class:`~sea_arm.errors.ModelCheckWarning`."""
    problems = model_problems(urdf_path)
    for line in problems:
        warnings.warn(line, ModelCheckWarning, stacklevel=stacklevel)
    return problems


__all__ = ["inertial_less_links", "model_problems", "warn_model_problems", "case_match"]
