"""Spring geometry: validity errors, and the printable STL is a closed, oriented surface."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sea_arm.design.files import extrude_to_triangles, read_stl, write_stl
from sea_arm.design.geometry import SpringGeometry
from sea_arm.design.mesh import mesh_spring_2d
from sea_arm.errors import DesignError

VOLUME_TOL = 1e-6  # relative: the STL's enclosed volume vs area x thickness (float32 file)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"coil_thickness_m": 0.3e-3}, "thinner than the 0.4 mm nozzle"),
        (
            {"spires": 10, "coil_thickness_m": 4e-3, "sweep_angle_rad": math.radians(90)},
            "no clearance",
        ),  # fmt: skip
        ({"hub_rim_m": 0.01, "ring_rim_m": 0.01}, "no clearance"),
        (
            {"coil_thickness_m": 6e-3, "spires": 2, "sweep_angle_rad": math.radians(180)},
            "self-intersection",
        ),  # fmt: skip
        ({"family": "zigzag"}, "family='zigzag'"),
    ],
)
def test_invalid_geometry_is_refused_in_one_line(changes, message):
    with pytest.raises(DesignError) as err:
        dataclasses.replace(SpringGeometry(), **changes).check()
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_max_sweep_keeps_the_gap():
    gap = 1.2e-3
    for family in ("s-curve", "spiral"):
        shaped = SpringGeometry(family=family).with_max_sweep(gap)
        assert shaped.arm_gap_m() >= gap - 1e-9
        shaped.check(gap)


def test_stl_is_watertight_and_outward(tmp_path):
    geometry = SpringGeometry(spires=6)
    mesh = mesh_spring_2d(geometry, 2e-3)
    path = tmp_path / "spring.stl"
    write_stl(path, *extrude_to_triangles(mesh.points_m, mesh.triangles, geometry.thickness_m))
    vertices, faces = read_stl(path)  # vertices merged by exact position [mm]
    directed = np.vstack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    undirected, counts = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    assert (counts == 2).all(), "every edge shared by exactly two triangles"
    assert len(np.unique(directed, axis=0)) == len(directed), "consistently oriented"
    p0, p1, p2 = (vertices[faces[:, k]].astype(float) for k in range(3))
    volume = np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0  # [mm^3], > 0: outward
    x, y = mesh.points_m * 1e3
    a, b, c = mesh.triangles
    area = 0.5 * ((x[b] - x[a]) * (y[c] - y[a]) - (x[c] - x[a]) * (y[b] - y[a])).sum()
    assert volume == pytest.approx(area * geometry.thickness_m * 1e3, rel=VOLUME_TOL)
