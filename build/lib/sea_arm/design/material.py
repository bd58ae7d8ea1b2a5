"""Spring material: linear-elastic constants, density, an effective-modulus factor and the
allowable stress.

The defaults are the paper's TPU (section 3.3: E = 26 MPa, nu = 0.48, rho = 1220 kg/m^3, "based on
manufacturer specifications"). The paper's E matches the tensile modulus of the Ultimaker TPU 95A
technical data sheet (ISO 527 on printed bars), whose tensile stress at yield, 8.6 MPa, is the
strength we design against. The allowable von Mises stress is that yield stress divided by a
safety factor of 2 (modelling choice): printed TPU is weaker across layers than along them (about
half, in published as-built tensile data) and the spring is printed at 50 % infill (Table 4).

``effective_modulus_factor`` scales E for infill and FDM anisotropy. The paper's measured spring was
0.6 % stiffer than its FEA (0.066 vs 0.0656 N m/deg; it attributes its < 3 % discrepancy to FDM
anisotropy), so 1.0 is the default; a measured spring's Ks / FEA Ks is the factor to use.

.. math::

    G = \\frac{E}{2 (1 + \\nu)}, \\qquad
    \\lambda_{plane\\ stress} = \\frac{E \\nu}{1 - \\nu^2}
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import DesignError

PAPER_TPU_YOUNGS_MODULUS_PA = 26.0e6  # paper, section 3.3
PAPER_TPU_POISSON_RATIO = 0.48  # paper, section 3.3
PAPER_TPU_DENSITY_KG_PER_M3 = 1220.0  # paper, section 3.3
TPU_95A_YIELD_STRESS_PA = 8.6e6  # Ultimaker TPU 95A data sheet: tensile stress at yield
DESIGN_SAFETY_FACTOR = 2.0  # modelling choice: layer adhesion and 50 % infill (see module doc)


@dataclass(frozen=True)
class Material:
    """A linear-elastic spring material in SI units."""

    name: str = "TPU 95A"
    youngs_modulus_pa: float = PAPER_TPU_YOUNGS_MODULUS_PA  # [Pa]
    poisson_ratio: float = PAPER_TPU_POISSON_RATIO  # [-]
    density_kg_per_m3: float = PAPER_TPU_DENSITY_KG_PER_M3  # [kg/m^3]
    effective_modulus_factor: float = 1.0  # [-] E_eff = factor x E (infill, anisotropy)
    yield_stress_pa: float = TPU_95A_YIELD_STRESS_PA  # [Pa]
    safety_factor: float = DESIGN_SAFETY_FACTOR  # [-]

    def __post_init__(self):
        for key in ("youngs_modulus_pa", "density_kg_per_m3", "effective_modulus_factor",
                    "yield_stress_pa"):  # fmt: skip
            value = getattr(self, key)
            if not (value > 0 and math.isfinite(value)):
                raise DesignError(f"material.{key}={value!r}: must be a finite number > 0")
        if not 0.0 <= self.poisson_ratio < 0.5:
            raise DesignError(f"material.poisson_ratio={self.poisson_ratio!r}: must be in [0, 0.5)")
        if not self.safety_factor >= 1.0:
            raise DesignError(f"material.safety_factor={self.safety_factor!r}: must be >= 1")

    @property
    def effective_modulus_pa(self) -> float:
        """Young's modulus the FEA uses [Pa]."""
        return self.youngs_modulus_pa * self.effective_modulus_factor

    @property
    def shear_modulus_pa(self) -> float:
        """G = E_eff / 2(1 + nu) [Pa]."""
        return self.effective_modulus_pa / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def allowable_stress_pa(self) -> float:
        """Largest von Mises stress a design may reach [Pa]: yield / safety factor."""
        return self.yield_stress_pa / self.safety_factor

    def lame_plane_stress(self) -> tuple[float, float]:
        """(lambda, mu) of plane stress [Pa]."""
        e, nu = self.effective_modulus_pa, self.poisson_ratio
        return e * nu / (1.0 - nu * nu), self.shear_modulus_pa

    def lame_3d(self) -> tuple[float, float]:
        """(lambda, mu) of 3D elasticity [Pa]."""
        e, nu = self.effective_modulus_pa, self.poisson_ratio
        return e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu)), self.shear_modulus_pa
