"""Spring FEA against closed forms: an annulus in plane torsion and a plane-stress cantilever."""

from __future__ import annotations

import math

import pytest

from sea_arm.design.fea import cantilever_tip_deflection_m, convergence_study, torsion_of_mesh
from sea_arm.design.geometry import SpringGeometry
from sea_arm.design.material import Material
from sea_arm.design.mesh import mesh_annulus

CLOSED_FORM_TOL = 0.02  # relative: the 2 %
CONVERGED_TOL_PERCENT = 1.0  # Ks change between the last two refinements [%]
MASS_TOL = 0.005  # relative: polygonal circles lose a little area
STRESS_TOL = 0.05  # relative: peak of a P2 stress field at quadrature points vs the edge value


def test_annulus_in_plane_torsion_matches_closed_form():
    """theta = T/(4 pi G t) (1/a^2 - 1/b^2): Ks = 4 pi G t / (1/a^2 - 1/b^2)."""
    material = Material()
    a, b, t = 0.0125, 0.035, 0.008  # the paper's 25 / 70 mm envelope [m]
    result = torsion_of_mesh(mesh_annulus(a, b, 0.002), a, b, material, t)
    g = material.youngs_modulus_pa / (2 * (1 + material.poisson_ratio))
    ks_exact = 4 * math.pi * g * t / (1 / a**2 - 1 / b**2)
    assert result.stiffness_nm_per_rad == pytest.approx(ks_exact, rel=CLOSED_FORM_TOL)
    rho = material.density_kg_per_m3
    assert result.mass_kg == pytest.approx(rho * t * math.pi * (b**2 - a**2), rel=MASS_TOL)
    inertia = rho * t * math.pi * (b**4 - a**4) / 2
    assert result.inertia_kg_m2 == pytest.approx(inertia, rel=2 * MASS_TOL)
    # shear stress of plane torsion, tau = T / (2 pi r^2 t), peaks at the inner edge
    tau_max = ks_exact / (2 * math.pi * a**2 * t)
    assert result.peak_von_mises_pa_per_rad == pytest.approx(math.sqrt(3) * tau_max, rel=STRESS_TOL)


@pytest.mark.parametrize("modulus_factor", [1.0, 0.7])
def test_plane_stress_cantilever_matches_timoshenko(modulus_factor):
    """delta = P L^3 / 3 E I + P L / (kappa G A), kappa = 5/6, L/h = 20."""
    material = Material(effective_modulus_factor=modulus_factor)
    length, height, thickness, load = 0.1, 0.005, 0.008, 0.01  # [m, m, m, N]
    deflection = cantilever_tip_deflection_m(length, height, thickness, load, material, height / 3)
    e = material.effective_modulus_pa
    g = e / (2 * (1 + material.poisson_ratio))
    inertia = thickness * height**3 / 12
    exact = load * length**3 / (3 * e * inertia) + load * length / (5 / 6 * g * thickness * height)
    assert deflection == pytest.approx(exact, rel=CLOSED_FORM_TOL)


def test_convergence_study_reports_changes_below_one_percent():
    rows = convergence_study(SpringGeometry(spires=6), Material(), refinements=(0.5, 1.0))
    assert rows[0]["change_percent"] is None
    assert abs(rows[-1]["change_percent"]) < CONVERGED_TOL_PERCENT
    assert rows[-1]["elements"] > rows[0]["elements"]


@pytest.mark.parametrize("family", ["spiral", "s-curve"])
def test_stiffness_rises_with_the_spire_count(family):
    """More arms in parallel, each with less room to sweep (the sweep's envelope check relies on
    it): Ks per mm of thickness at 6, 8 and 10 spires on the paper's envelope."""
    from sea_arm.design.sweep import DesignTarget, SweepConfig, evaluate

    target = DesignTarget(stiffness_nm_per_rad=math.degrees(0.066), max_torque_nm=0.64)
    config = SweepConfig()
    ks = [
        evaluate(SpringGeometry(family=family, spires=n), target, Material(), config)[
            "ks_per_mm_nm_per_deg"
        ]
        for n in (6, 8, 10)
    ]
    assert ks[0] < ks[1] < ks[2], ks


def test_print_tolerances_bracket_the_drawn_spring():
    """The spread at print tolerances: a thinner arm or a sharper root is softer, a wider arm or a
    rounder root stiffer, and the modulus corners are exact because Ks is linear in E (checked
    here by a solve at 0.7 E)."""
    import dataclasses

    from sea_arm.design.fea import analyse_torsion
    from sea_arm.design.tolerance import MODULUS_FACTORS, print_tolerances, tolerance_line

    geometry = SpringGeometry(family="spiral", spires=6, coil_thickness_m=0.003,
                              thickness_m=0.008, sweep_angle_rad=math.radians(60))  # fmt: skip
    material = Material()
    nominal = analyse_torsion(geometry, material).stiffness_nm_per_rad
    table = print_tolerances(geometry, material, nominal)
    change = {name: c["change_percent"] for name, c in table["corners"].items()}
    assert change["coil_width_minus_0.2mm"] < 0 < change["coil_width_plus_0.2mm"]
    assert change["fillet_minus_0.5mm"] < 0 < change["fillet_plus_0.5mm"]
    # an arm's bending stiffness goes with the cube of its width: +-0.2 mm on 3 mm is -19/+21 %
    assert (
        -40 < change["coil_width_minus_0.2mm"] < -10 and 10 < change["coil_width_plus_0.2mm"] < 45
    )
    assert table["geometry_spread_percent"] == [min(change.values()), max(change.values())]
    softer = dataclasses.replace(material, youngs_modulus_pa=material.youngs_modulus_pa * 0.7)
    softer_ks = analyse_torsion(geometry, softer).stiffness_nm_per_rad
    assert softer_ks == pytest.approx(0.7 * nominal, rel=1e-9)
    assert table["modulus_spread_percent"] == [-30.0, 100.0] and MODULUS_FACTORS == (0.7, 2.0)
    assert "Ks at print tolerances" in tolerance_line(table)


def test_a_corner_the_mesher_never_finishes_is_reported_not_waited_for(monkeypatch):
    """gmsh meshes some corners for ever (the shoulder spring's 1.5 mm fillet): each corner runs
    in a process of its own and one past the deadline is reported, the others kept."""
    import time

    from sea_arm.design import tolerance

    def stuck_second(geometry, material):
        if geometry.fillet_radius_m > 0.0012:  # the +0.5 mm fillet corner never ends
            time.sleep(60)
        return type("R", (), {"stiffness_nm_per_rad": 1.0 + geometry.coil_thickness_m})()

    monkeypatch.setattr(tolerance, "analyse_torsion", stuck_second)
    monkeypatch.setattr(tolerance, "CORNER_TIMEOUT_S", 2.0)
    start = time.monotonic()
    table = tolerance.print_tolerances(SpringGeometry(), Material(), 1.003)
    assert time.monotonic() - start < 10
    corners = table["corners"]
    assert not corners["fillet_plus_0.5mm"]["printable"]
    assert "did not finish in 2 s" in corners["fillet_plus_0.5mm"]["reason"]
    assert all(c["printable"] for k, c in corners.items() if k != "fillet_plus_0.5mm")
