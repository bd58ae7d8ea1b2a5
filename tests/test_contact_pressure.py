"""Contact pressure from the robot's surfaces (sea_arm/safety/pfl/contact.py) against Hertz's
formulas worked by hand, and the whole ISO/TS 15066 body model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sea_arm.model.description import REGION_NAMES as DESCRIPTION_REGIONS
from sea_arm.safety.pfl import contact
from sea_arm.safety.pfl.body_model import AREAS, REGIONS, areas_of


def test_the_body_model_is_annex_a_whole():
    assert len(AREAS) == 29 and len(REGIONS) == 12
    assert sorted(a.number for a in AREAS.values()) == list(range(1, 30))
    assert set(DESCRIPTION_REGIONS) == set(REGIONS)
    # a region's pressure limit is its lowest area's; transient is twice, none on the head
    assert REGIONS["hand"].pressure_limit_n_per_cm2 == 190.0  # back of the hand, non-dominant
    assert REGIONS["chest"].pressure_limit_n_per_cm2 == 120.0  # sternum
    assert AREAS["sternum"].pressure_limit(transient=True) == 240.0
    assert AREAS["temple"].pressure_limit(transient=True) == 0.0
    assert sum(len(areas_of(r)) for r in REGIONS) == 29


def test_a_cylinder_on_the_forearm_matches_hertz_by_hand():
    # a 20 mm radius tube, 40 mm long, pressed with 100 N across the forearm muscle (60 mm
    # wide: the whole 40 mm touch). Tissue: E* = K / (2 a_ref), K = 40 N/mm, a_ref = the
    # radius of 1 cm^2 = 5.6419 mm: E* = 3.5449 MPa. Half-width b = sqrt(4 F R / (pi L E*))
    # = sqrt(8 / 445,470) = 4.2378 mm; peak p0 = 2F / (pi b L) = 200 / 5.3254e-4 Pa
    # = 37.56 N/cm^2; area 2 b L = 3.390 cm^2.
    tube = contact.Surface("forearm", "line", 0.020, 0.040, "cylinder side")
    area_m2, peak_pa = contact.hertz(100.0, tube, AREAS["forearm_muscle"])
    assert peak_pa / 1e4 == pytest.approx(37.56, rel=0.02)
    assert area_m2 * 1e4 == pytest.approx(3.390, rel=0.02)
    # and the force at which it reaches the transient limit (360 N/cm^2) gives that pressure
    force = contact.force_at_pressure(360.0, tube, AREAS["forearm_muscle"])
    assert contact.hertz(force, tube, AREAS["forearm_muscle"])[1] / 1e4 == pytest.approx(360.0)


def test_a_sphere_on_the_palm_matches_hertz_by_hand():
    # a 5 mm radius knob pressed with 50 N on the palm: E* = 75e3 / (2 x 5.6419e-3) = 6.6467
    # MPa; a = (3 F R / 4 E*)^(1/3) = (0.75 / 2.6587e7)^(1/3) = 3.0436 mm; p0 = 3F / (2 pi a^2)
    # = 257.7 N/cm^2: over the palm's 260 quasi-static limit by a hair, under the transient 520
    knob = contact.Surface("hand", "point", 0.005, math.inf, "sphere")
    _, peak_pa = contact.hertz(50.0, knob, AREAS["palm_d"])
    assert peak_pa / 1e4 == pytest.approx(257.7, rel=0.02)
    check = contact.pressure_check(50.0, [knob], AREAS["palm_d"], transient=False)
    assert check["pass"] and check["pressure_n_per_cm2"] < 260.0
    assert not contact.pressure_check(52.0, [knob], AREAS["palm_d"], transient=False)["pass"]


def test_an_edge_is_capped_at_the_width_of_what_it_crosses_and_the_sharpest_surface_limits():
    edge = contact.Surface("forearm", "line", 0.001, 0.5, "box edge")
    tube = contact.Surface("forearm", "line", 0.025, 0.2, "cylinder side")
    finger, palm = AREAS["forefinger_pad_d"], AREAS["palm_d"]
    # across a 15 mm finger only 15 mm of the edge touches: the pressure of a 15 mm edge
    short = contact.Surface("forearm", "line", 0.001, 0.015, "box edge")
    assert contact.hertz(20.0, edge, finger) == pytest.approx(contact.hertz(20.0, short, finger))
    assert contact.hertz(20.0, edge, palm)[1] < contact.hertz(20.0, edge, finger)[1]
    assert contact.limiting_surface([tube, edge], palm) is edge


def _urdf(tmp_path, geometry: str) -> str:
    path = tmp_path / "one.urdf"
    path.write_text(
        f"""<robot name="one"><link name="base"/><link name="arm"><collision><geometry>
        {geometry}</geometry></collision></link>
        <joint name="j" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"""
    )
    return str(path)


def test_surfaces_come_from_the_urdf_and_from_a_mesh(tmp_path):
    trimesh = pytest.importorskip("trimesh")
    found = contact.link_surfaces(
        _urdf(tmp_path, '<cylinder radius="0.03" length="0.2"/>'), {"arm"}, 0.002
    )["arm"]
    assert {(s.kind, s.radius_m) for s in found} == {("line", 0.03), ("line", 0.002)}
    # a tessellated sphere of 40 mm: the smallest convex radius over its uneven triangles is
    # within 20 % under the sphere's (the safe side)
    trimesh.creation.icosphere(subdivisions=3, radius=0.04).export(tmp_path / "ball.stl")
    ball = contact.link_surfaces(
        _urdf(tmp_path, '<mesh filename="ball.stl"/>'), {"arm"}
    )["arm"]  # fmt: skip
    curved = [s for s in ball if s.label.startswith("mesh, smallest")]
    assert curved and 0.8 * 0.04 <= curved[0].radius_m <= 0.04 * 1.001
    assert curved[0].length_m == pytest.approx(0.08, rel=0.01)  # across its smallest extent
    # a tessellated 30 mm tube reads 2/3 to 1 of its radius (the safe side) and has sharp rims
    trimesh.creation.cylinder(radius=0.03, height=0.1, sections=48).export(tmp_path / "t.stl")
    tube = contact.link_surfaces(_urdf(tmp_path, '<mesh filename="t.stl"/>'), {"arm"}, 0.002)
    radii = {s.label: s.radius_m for s in tube["arm"]}
    assert 0.02 - 1e-4 <= radii["mesh, smallest convex radius"] <= 0.03 + 1e-4
    assert radii["mesh edge (filleted)"] == 0.002
    # a curve tighter than the fillet is an edge with that fillet
    tight = contact.link_surfaces(_urdf(tmp_path, '<mesh filename="t.stl"/>'), {"arm"}, 0.05)
    assert {s.radius_m for s in tight["arm"]} == {0.05}


def test_the_tissue_modulus_gives_the_region_its_spring_constant():
    # a flat punch of 1 cm^2 on the half-space: stiffness 2 E* a_ref is the region's K
    a_ref = math.sqrt(1e-4 / math.pi)
    for name, region in REGIONS.items():
        assert 2 * contact.tissue_modulus_pa(name) * a_ref == pytest.approx(
            region.spring_constant_n_per_m
        )
    assert np.isfinite(contact.tissue_modulus_pa("abdomen"))
