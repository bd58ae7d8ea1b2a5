"""Spring design: parametric planar torsional spring geometry, gmsh meshing, scikit-fem FEA
(stiffness, von Mises stress, mass, inertia), the paper's design sweep and a design's files.

This folder owns everything from a spring's shape to its ``spring.toml``; the simulation reads
a design through :func:`read_design` and :func:`read_curve_csv` only (``springs.NAME.design``,
``springs.NAME.curve_csv``), which need neither gmsh nor scikit-fem. gmsh is imported by the
meshing functions only; scikit-fem by :mod:`sea_arm.design.fea` when it is first used.
"""

from __future__ import annotations

from .files import read_curve_csv, read_design
from .geometry import FAMILIES, SpringGeometry
from .material import Material


def __getattr__(name: str):
    # the FEA and the sweep pull in scikit-fem and gmsh: loaded on first use, not with config
    if name in ("analyse_torsion", "compare_3d", "convergence_study", "TorsionResult"):
        from . import fea

        return getattr(fea, name)
    if name in ("DesignTarget", "SweepConfig", "sweep"):
        from . import sweep as _sweep

        return getattr(_sweep, name)
    if name in ("analyse", "design"):
        from . import procedure

        return getattr(procedure, name)
    raise AttributeError(name)


__all__ = [
    "FAMILIES",
    "DesignTarget",
    "Material",
    "SpringGeometry",
    "SweepConfig",
    "TorsionResult",
    "analyse",
    "analyse_torsion",
    "compare_3d",
    "convergence_study",
    "design",
    "read_curve_csv",
    "read_design",
    "sweep",
]
