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
