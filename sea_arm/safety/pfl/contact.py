r"""Contact pressure from the robot's own surfaces: a Hertz contact of each link's sharpest
surface on the body area's tissue.

**The surfaces** (:func:`link_surfaces`), from each link's collision and visual shapes:

- a cylinder: its side (a line contact of radius :math:`r` along its length) and its two rims
  (edges);
- a sphere: a point contact of its radius;
- a box: its edges (the sharpest of it: a face never presses harder than the edge that bounds
  it), each of the box's shortest edge length;
- a mesh: its smallest convex radius, from the dihedral angle :math:`\theta` between adjacent
  faces over the distance :math:`d` of their centroids across the shared edge,
  :math:`r = d/\theta` (the faces of a tessellated sphere of radius :math:`r` turn by
  :math:`\theta = d/r`: an icosphere's uneven triangles read 0.87 of it, a tessellated
  cylinder's 2/3 to 1, on the safe side), at least the edges' fillet, as a line contact across
  the mesh's smallest extent; and its sharp edges
  (faces meeting at more than ``SHARP_EDGE_DEG``) as edges, the longest of them.

A CAD primitive's edge is sharp (radius 0, an infinite pressure): edges are taken with a fillet
of ``edge_radius_m`` (``EDGE_RADIUS_M``, 1 mm, a modelling choice: a printed or moulded part's
usual edge; give the real one where it is known).

**The tissue** of a body region is an elastic half-space of effective modulus
:math:`E^* = K / (2 a_{ref})`: the modulus whose flat circular punch of the reference area
:math:`A_{ref}` = 1 cm² (:math:`a_{ref} = \sqrt{A_{ref}/\pi}`, the area the pressure limits are
quoted per) has the region's effective spring constant :math:`K` (ISO/TS 15066 Table A.3;
Boussinesq: a flat punch of radius :math:`a` on a half-space has stiffness :math:`2E^*a`). A
modelling choice, stated: it makes the tissue as stiff as the body model says, which gives small
contact areas (conservative pressures).

**Hertz** (Johnson, *Contact Mechanics*, ch. 4), a rigid surface on the tissue with force
:math:`F`:

- line contact (cylinder or edge of radius :math:`R`, length :math:`L`, capped at the width of
  the body area it crosses): half-width :math:`b = \sqrt{4FR/(\pi L E^*)}`, area :math:`2bL`,
  peak pressure :math:`p_0 = 2F/(\pi b L) = \sqrt{F E^*/(\pi R L)}`;
- point contact (sphere of radius :math:`R`): radius :math:`a = (3FR/4E^*)^{1/3}`, area
  :math:`\pi a^2`, peak pressure :math:`p_0 = 3F/(2\pi a^2)`.

The peak pressure is judged against the area's limit (ISO/TS 15066's pressures are the peak a
pressure film reads). Inverted, the force at which a surface reaches the limit :math:`p`:
:math:`F = \pi R L p^2 / E^*` (line), :math:`F = \pi^3 R^2 p^3 / (6 E^{*2})` (point).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .body_model import CM2_PER_M2, REGIONS, BodyArea

EDGE_RADIUS_M = 1.0e-3  # a primitive's edge, filleted (a modelling choice) [m]
REFERENCE_AREA_M2 = 1.0e-4  # the area the pressure limits are quoted per [m^2]
SHARP_EDGE_DEG = 30.0  # mesh faces meeting at more than this form an edge
PA_PER_N_CM2 = 1.0e4


@dataclass(frozen=True)
class Surface:
    """A convex surface of a link that can press on a person.

    Attributes:
        link: the link's name. kind: ``line`` (a cylinder's side, an edge) or ``point`` (a
        sphere, a mesh's rounded corner). radius_m: its radius [m]; length_m: a line contact's
        length [m] (inf for a point). label: where it is, in words.
    """

    link: str
    kind: str
    radius_m: float
    length_m: float
    label: str

    def describe(self) -> str:
        return f"{self.link} {self.label}, r = {self.radius_m * 1e3:.3g} mm"


def tissue_modulus_pa(region_name: str) -> float:
    """The tissue's effective modulus E* = K / (2 a_ref) of a body region [Pa]."""
    a_ref = math.sqrt(REFERENCE_AREA_M2 / math.pi)
    return REGIONS[region_name].spring_constant_n_per_m / (2.0 * a_ref)


def _length(surface: Surface, area: BodyArea) -> float:
    return min(surface.length_m, area.width_m)


def hertz(force_n: float, surface: Surface, area: BodyArea) -> tuple[float, float]:
    """Contact area [m^2] and peak pressure [Pa] of ``surface`` pressed on ``area`` with
    ``force_n`` [N]."""
    if force_n <= 0.0:
        return 0.0, 0.0
    e = tissue_modulus_pa(area.region)
    r = surface.radius_m
    if surface.kind == "line":
        length = _length(surface, area)
        b = math.sqrt(4.0 * force_n * r / (math.pi * length * e))
        return 2.0 * b * length, 2.0 * force_n / (math.pi * b * length)
    a = (3.0 * force_n * r / (4.0 * e)) ** (1.0 / 3.0)
    return math.pi * a * a, 3.0 * force_n / (2.0 * math.pi * a * a)


def force_at_pressure(pressure_n_per_cm2: float, surface: Surface, area: BodyArea) -> float:
    """The force [N] at which ``surface`` reaches a peak pressure [N/cm^2] on ``area``."""
    p = pressure_n_per_cm2 * PA_PER_N_CM2
    e = tissue_modulus_pa(area.region)
    r = surface.radius_m
    if surface.kind == "line":
        return math.pi * r * _length(surface, area) * p * p / e
    return math.pi**3 * r * r * p**3 / (6.0 * e * e)


def limiting_surface(surfaces: list[Surface], area: BodyArea) -> Surface:
    """The surface that reaches ``area``'s pressure limit at the lowest force."""
    return min(surfaces, key=lambda s: force_at_pressure(area.pressure_n_per_cm2, s, area))


def pressure_check(force_n: float, surfaces: list[Surface], area: BodyArea,
                   transient: bool) -> dict:  # fmt: skip
    """``area``'s peak pressure under ``force_n`` from its limiting surface, against its limit."""
    surface = limiting_surface(surfaces, area)
    contact_m2, peak_pa = hertz(force_n, surface, area)
    limit = area.pressure_limit(transient)
    pressure = peak_pa / PA_PER_N_CM2
    return {
        "area": area.name,
        "region": area.region,
        "surface": surface.describe(),
        "radius_mm": surface.radius_m * 1e3,
        "force_n": force_n,
        "contact_area_cm2": contact_m2 * CM2_PER_M2,
        "pressure_n_per_cm2": pressure,
        "pressure_limit_n_per_cm2": limit,
        "force_at_limit_n": force_at_pressure(limit, surface, area) if limit > 0 else 0.0,
        "pass": bool(pressure <= limit) if limit > 0 else force_n <= 0.0,
    }


def _floats(text: str | None, default: str) -> list[float]:
    return [float(v) for v in (text or default).split()]


def _mesh_surfaces(link: str, mesh: ET.Element, base: Path, edge_radius_m: float) -> list[Surface]:
    """A mesh's smallest convex radius and its longest sharp edge (none: an unreadable file)."""
    import trimesh

    filename = mesh.get("filename", "")
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = Path(filename) if Path(filename).is_absolute() else base / filename
    if "://" in filename or not path.is_file():
        return []
    try:
        loaded = trimesh.load(str(path), force="mesh", process=True)
    except Exception:  # an unreadable mesh: left out, as by the speed analysis
        return []
    scale = _floats(mesh.get("scale"), "1 1 1")
    if len(loaded.faces) < 2:
        return []
    loaded.apply_scale(scale if len(set(scale)) > 1 else scale[0])
    angles = np.asarray(loaded.face_adjacency_angles)
    convex = np.asarray(loaded.face_adjacency_convex, dtype=bool)
    pairs = np.asarray(loaded.face_adjacency)
    centroids = np.asarray(loaded.triangles_center)
    vertices = np.asarray(loaded.vertices)
    shared = np.asarray(loaded.face_adjacency_edges)
    along = vertices[shared[:, 1]] - vertices[shared[:, 0]]
    along /= np.maximum(np.linalg.norm(along, axis=1), 1e-15)[:, None]
    apart = centroids[pairs[:, 0]] - centroids[pairs[:, 1]]
    # the centroids' distance across the shared edge (a cylinder's triangles are offset along it)
    apart -= np.sum(apart * along, axis=1)[:, None] * along
    distance = np.linalg.norm(apart, axis=1)
    sharp = math.radians(SHARP_EDGE_DEG)
    out = []
    curved = convex & (angles > 1e-3) & (angles < sharp)
    if curved.any():
        # a curve tighter than the edges' fillet is an edge with that fillet; a curved patch
        # touches as a line across the smallest extent of the mesh
        radius = max(float(np.min(distance[curved] / angles[curved])), edge_radius_m)
        extent = float(np.min(np.ptp(np.asarray(loaded.vertices), axis=0)))
        out.append(Surface(link, "line", radius, extent, "mesh, smallest convex radius"))
    edges = convex & (angles >= sharp)
    if edges.any():
        ends = shared[edges]
        length = float(np.max(np.linalg.norm(vertices[ends[:, 0]] - vertices[ends[:, 1]], axis=1)))
        out.append(Surface(link, "line", edge_radius_m, length, "mesh edge (filleted)"))
    return out


def _shape_surfaces(link: str, geometry: ET.Element, base: Path,
                    edge_radius_m: float) -> list[Surface]:  # fmt: skip
    cylinder = geometry.find("cylinder")
    if cylinder is not None:
        r, length = float(cylinder.get("radius")), float(cylinder.get("length"))
        return [
            Surface(link, "line", r, length, "cylinder side"),
            Surface(link, "line", edge_radius_m, math.pi * r, "cylinder rim (filleted)"),
        ]
    sphere = geometry.find("sphere")
    if sphere is not None:
        return [Surface(link, "point", float(sphere.get("radius")), math.inf, "sphere")]
    box = geometry.find("box")
    if box is not None:
        shortest = min(_floats(box.get("size"), "0 0 0"))
        return [Surface(link, "line", edge_radius_m, shortest, "box edge (filleted)")]
    mesh = geometry.find("mesh")
    if mesh is not None:
        return _mesh_surfaces(link, mesh, base, edge_radius_m)
    return []


def link_surfaces(urdf_path: str | Path, links: set[str],
                  edge_radius_m: float = EDGE_RADIUS_M) -> dict[str, list[Surface]]:  # fmt: skip
    """The convex surfaces of every link in ``links`` that has a shape (collision or visual)."""
    base = Path(urdf_path).resolve().parent
    out: dict[str, list[Surface]] = {}
    for link in ET.parse(urdf_path).getroot().iter("link"):
        name = link.get("name")
        if name not in links:
            continue
        found = []
        for element in (*link.findall("collision"), *link.findall("visual")):
            geometry = element.find("geometry")
            if geometry is not None:
                found += _shape_surfaces(name, geometry, base, edge_radius_m)
        if found:
            out[name] = found
    return out
