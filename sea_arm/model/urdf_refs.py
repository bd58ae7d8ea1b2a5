"""What a URDF refers to, made to hold wherever seaify writes its output: mesh files and joints.

**Meshes.** Every ``<mesh filename>`` and ``<texture filename>`` becomes an absolute path, so the
output loads in PyBullet, Pinocchio (urdfdom) and any other reader from any folder. PyBullet
resolves ``package://`` against the URDF's own folder only and ``setAdditionalSearchPath`` does
not help (REFERENCE.md), so rewriting is the one way that works everywhere. A relative path is
taken from the URDF's folder; ``file://`` is a plain path; ``package://PKG/REST`` is looked for,
first hit wins, in:

1. each folder given to seaify (``--package-path DIR``, ``package_dirs=``): ``DIR/PKG/REST``, or
   ``DIR/REST`` when ``DIR`` is the package itself (its name is ``PKG``);
2. the URDF's folder, ``URDF_DIR/PKG/REST`` (what PyBullet does with the original file);
3. the URDF's ancestors: ``A/REST`` for an ancestor ``A`` named ``PKG`` (a ROS package laid out as
   ``PKG/urdf/robot.urdf``), and ``A/PKG/REST`` (a workspace's ``src/``);
4. each folder of the ``ROS_PACKAGE_PATH`` environment variable, as in 1.

A mesh found nowhere keeps its text and is reported (:class:`~sea_arm.errors.MeshWarning`).

**Joints.** seaify renames a joint ``J`` to ``J_motor``; every reference to ``J`` outside its own
element is renamed with it and reported: ``<transmission>`` and ``<ros2_control>`` joints (the
actuator drives the motor side), ``<mimic joint>`` of other joints, ``<gazebo reference>`` and
joint names in Gazebo plugin parameters.
"""

from __future__ import annotations

import os
import urllib.parse
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

PACKAGE_PATH_ENV = "ROS_PACKAGE_PATH"
PACKAGE_SCHEME = "package://"
FILE_SCHEME = "file://"
MESH_ELEMENTS = ("mesh", "texture")  # elements whose filename is a file next to the URDF


def _env_dirs() -> list[Path]:
    return [Path(d) for d in os.environ.get(PACKAGE_PATH_ENV, "").split(os.pathsep) if d]


def _in_package_dirs(dirs: list[Path], package: str, rest: str) -> list[Path]:
    out = []
    for folder in dirs:
        out.append(folder / package / rest)
        if folder.name == package:
            out.append(folder / rest)
    return out


def mesh_candidates(
    filename: str, urdf_dir: Path, package_dirs: list[Path] | tuple[Path, ...] = ()
) -> list[Path]:
    """Where ``filename`` (as written in a URDF in ``urdf_dir``) may be, in search order."""
    package_dirs = [Path(d) for d in package_dirs]
    if filename.startswith(PACKAGE_SCHEME):
        package, _, rest = urllib.parse.unquote(filename[len(PACKAGE_SCHEME) :]).partition("/")
        candidates = _in_package_dirs(package_dirs, package, rest)
        candidates.append(urdf_dir / package / rest)
        for ancestor in [urdf_dir, *urdf_dir.parents]:
            if ancestor.name == package:
                candidates.append(ancestor / rest)
            candidates.append(ancestor / package / rest)
        return candidates + _in_package_dirs(_env_dirs(), package, rest)
    if filename.startswith(FILE_SCHEME):
        return [Path(urllib.parse.unquote(filename[len(FILE_SCHEME) :]))]
    if "://" in filename:  # model://, http://: nothing sea-arm can look up
        return []
    path = Path(filename)
    return [path if path.is_absolute() else urdf_dir / path]


def resolve_mesh(
    filename: str, urdf_dir: Path, package_dirs: list[Path] | tuple[Path, ...] = ()
) -> Path | None:
    """The absolute path of ``filename``, or ``None`` when it is found nowhere."""
    for candidate in mesh_candidates(filename, urdf_dir, package_dirs):
        if candidate.is_file():
            return candidate.resolve()
    return None


def absolute_meshes(
    robot: ET.Element, urdf_dir: Path, package_dirs: list[Path] | tuple[Path, ...] = ()
) -> list[str]:
    """Rewrite every mesh and texture file name of ``robot`` to an absolute path; returns the
    file names found nowhere (left as they were)."""
    missing = []
    for tag in MESH_ELEMENTS:
        for element in robot.iter(tag):
            filename = element.get("filename", "")
            if not filename:
                continue
            found = resolve_mesh(filename, urdf_dir, package_dirs)
            if found is None:
                missing.append(filename)
            else:
                element.set("filename", str(found))
    return missing


def search_text(urdf_dir: Path, package_dirs: Sequence[str | Path] = ()) -> str:
    """The search path, for a message."""
    dirs = [str(d) for d in package_dirs] + [f"{urdf_dir} (the URDF's folder and its parents)"]
    env = os.environ.get(PACKAGE_PATH_ENV)
    if env:
        dirs.append(f"${PACKAGE_PATH_ENV}={env}")
    return "; ".join(dirs)


def rename_joint_references(robot: ET.Element, old: str, new: str) -> list[str]:
    """Rename every reference to joint ``old`` outside its own ``<joint>`` element to ``new``;
    returns one note per reference renamed."""
    notes = []
    top_joints = {id(j) for j in robot.findall("joint")}
    for parent in robot.iter():
        name = parent.get("name")
        context = f'<{parent.tag} name="{name}">' if name else f"<{parent.tag}>"
        for child in list(parent):
            if not isinstance(child.tag, str):  # a comment
                continue
            if child.tag == "joint" and id(child) not in top_joints and child.get("name") == old:
                child.set("name", new)
                notes.append(f"{context}: joint '{old}' is now '{new}'")
            if child.tag == "mimic" and child.get("joint") == old:
                child.set("joint", new)
                notes.append(
                    f"{context}: mimics '{new}' now, the SEA's motor angle (not its arm angle)"
                )
            if child.tag == "gazebo" and child.get("reference") == old:
                child.set("reference", new)
                notes.append(f"<gazebo reference>: '{old}' is now '{new}'")
            if (
                parent.tag != "robot"
                and child.text
                and child.text.strip() == old
                and ("joint" in child.tag.lower())
            ):
                child.text = new
                notes.append(f"{context}: <{child.tag}> '{old}' is now '{new}'")
    return notes
