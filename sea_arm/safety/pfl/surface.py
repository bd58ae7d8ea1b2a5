"""The arm's outer points: where on each link a contact with a person can happen first.

We do not model where the person stands, so every link that has a collision shape (the parts
PyBullet lets touch anything: on the social arm the upper-arm tube, the forearm and the hand)
is represented by the outer points of its shapes: a box's 8 corners, a cylinder's two end rims
(``RIM_POINTS`` each), a sphere's 6 poles and 8 diagonals, a mesh the 8 corners of its
vertices' bounding box in its own frame (a box that encloses the mesh: its corners are at
least as fast as any point of the mesh, so a mesh link is judged conservatively). A rigid
body's point velocity is an affine function of the point, so its speed is convex in the point
and its largest value over a convex shape is reached at an extreme point: the corners and rims
bound the speed of every point of the link (a rim's 12 samples miss its exact maximum by at
most 3.4 % of :math:`r|\\omega|`). Links without a collision shape (the shoulder bracket and
the servo bodies near the shoulder axes) are left out; so is the fixed torso.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

RIM_POINTS = 12  # samples per cylinder rim (30 deg apart)


@dataclass(frozen=True)
class LinkPoints:
    """The outer points of one link, in its URDF frame [m]."""

    link: str
    points_m: np.ndarray  # (k, 3)


def _rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _mesh_points(mesh: ET.Element, base: Path) -> np.ndarray | None:
    """The 8 corners of a mesh's bounding box (scaled) in its own frame, or None when its file
    cannot be read (a ``package://`` path: seaify makes mesh paths absolute)."""
    import trimesh

    filename = mesh.get("filename", "")
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = Path(filename) if Path(filename).is_absolute() else base / filename
    if "://" in filename or not path.is_file():
        return None
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
        vertices = np.asarray(loaded.vertices, dtype=float)
    except Exception:  # an unreadable mesh: the link is left out, as before meshes were read
        return None
    if vertices.size == 0:
        return None
    scale = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
    vertices = vertices * scale
    low, high = vertices.min(axis=0), vertices.max(axis=0)
    return np.array([[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1])
                     for z in (low[2], high[2])])  # fmt: skip


def _shape_points(geometry: ET.Element, base: Path | None = None) -> np.ndarray | None:
    """Outer points of one URDF geometry in its own frame (None: an unreadable mesh)."""
    mesh = geometry.find("mesh")
    if mesh is not None:
        return _mesh_points(mesh, base or Path("."))
    box = geometry.find("box")
    if box is not None:
        half = np.array([float(v) for v in box.get("size").split()]) / 2.0
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        return signs * half
    cylinder = geometry.find("cylinder")
    if cylinder is not None:  # along its own z
        radius, length = float(cylinder.get("radius")), float(cylinder.get("length"))
        angles = np.arange(RIM_POINTS) * 2.0 * math.pi / RIM_POINTS
        rim = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=-1)
        return np.concatenate(
            [np.column_stack([rim, np.full(RIM_POINTS, z)]) for z in (-length / 2, length / 2)]
        )
    sphere = geometry.find("sphere")
    if sphere is not None:
        radius = float(sphere.get("radius"))
        poles = np.concatenate([np.eye(3), -np.eye(3)])
        diagonals = np.array(
            [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        ) / math.sqrt(3.0)
        return radius * np.concatenate([poles, diagonals])
    return None


def outer_points(urdf_path: str | Path, moving_links: set[str]) -> list[LinkPoints]:
    """The outer points of every link in ``moving_links`` that has a box, cylinder, sphere or
    (readable) mesh collision shape, in URDF order."""
    base = Path(urdf_path).resolve().parent
    robot = ET.parse(urdf_path).getroot()
    out = []
    for link in robot.iter("link"):
        name = link.get("name")
        if name not in moving_links:
            continue
        points = []
        for collision in link.findall("collision"):
            geometry = collision.find("geometry")
            local = _shape_points(geometry, base) if geometry is not None else None
            if local is None:
                continue
            origin = collision.find("origin")
            xyz = np.zeros(3)
            rotation = np.eye(3)
            if origin is not None:
                xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
                rotation = _rotation_rpy(*[float(v) for v in origin.get("rpy", "0 0 0").split()])
            points.append(local @ rotation.T + xyz)
        if points:
            out.append(LinkPoints(name, np.concatenate(points)))
    return out
