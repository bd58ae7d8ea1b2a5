"""Figures of a design: the von Mises field at the design load, the Fig. 5-style torque-deflection
curve, and the mesh-convergence study. matplotlib with the Agg backend (no display needed)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .fea import TorsionResult

PAPER_KS_NM_PER_DEG = 0.066  # paper, section 4.1 (measured)
PAPER_KSIM_NM_PER_DEG = 0.0656  # paper, section 4.1 (FEA)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def stress_figure(result: TorsionResult, record: dict, path: Path) -> None:
    """Von Mises stress [MPa] over the spring at the design load, element means."""
    plt = _pyplot()
    res = record["result"]
    deflection = math.radians(max(res["deflection_at_max_torque_deg"],
                                  record["design"]["design_deflection_deg"]))  # fmt: skip
    stress_mpa = result.element_von_mises_pa_per_rad * deflection / 1e6
    p, t = result.mesh.points_m * 1e3, result.mesh.triangles
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    art = ax.tripcolor(p[0], p[1], t.T, facecolors=stress_mpa, cmap="viridis", shading="flat")
    fig.colorbar(art, ax=ax, label="von Mises stress [MPa] (element mean)")
    g = record["geometry"]
    ax.set_title(
        f"{g['family']}, {g['spires']} spires, coil {g['coil_thickness_mm']:.1f} mm, "
        f"t {g['thickness_mm']:.1f} mm at {math.degrees(deflection):.1f} deg\n"
        f"peak {res['peak_von_mises_mpa']:.2f} MPa (quadrature points), allowable "
        f"{res['allowable_stress_mpa']:.2f} MPa",
        fontsize=9,
    )
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def torque_deflection_figure(record: dict, path: Path) -> None:
    """FEA torque against deflection with the target and the paper's lines (paper Fig. 5)."""
    plt = _pyplot()
    curve, res, des = record["curve"], record["result"], record["design"]
    x = np.asarray(curve["deflection_deg"])
    fig, ax = plt.subplots(figsize=(6, 4.2))
    label = f"FEA: Ks = {res['ks_nm_per_deg']:.4f} N m/deg, R2 = {res['r2']:.4f}"
    ax.plot(x, curve["torque_nm"], "o-", ms=3, label=label)
    if "target_ks_nm_per_deg" in des:
        ax.plot(x, des["target_ks_nm_per_deg"] * x, ":", color="k",
                label=f"target: {des['target_ks_nm_per_deg']:.4f} N m/deg")  # fmt: skip
    ax.plot(x, PAPER_KS_NM_PER_DEG * x, "--", color="gray", lw=0.8,
            label="paper, measured: 0.066 N m/deg")  # fmt: skip
    ax.axhline(des["max_torque_nm"], color="tab:red", lw=0.8,
               label=f"max torque {des['max_torque_nm']:.2f} N m")  # fmt: skip
    ax.axvline(des["design_deflection_deg"], color="tab:red", lw=0.8, ls=":")
    ax.set_xlabel("deflection [deg]")
    ax.set_ylabel("torque [N m]")
    ax.set_title("Torque-deflection of the designed spring (cf. paper Fig. 5)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def convergence_figure(rows: list[dict], path: Path) -> None:
    """Ks and peak stress against element count."""
    plt = _pyplot()
    n = [r["elements"] for r in rows]
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(n, [r["ks_nm_per_deg"] for r in rows], "o-", label="Ks")
    ax.set_xlabel("triangles (P2)")
    ax.set_ylabel("Ks [N m/deg]")
    ax2 = ax.twinx()
    ax2.semilogx(n, [r["peak_von_mises_mpa_at_10_deg"] for r in rows], "s--", color="tab:red",
                 label="peak von Mises at 10 deg")  # fmt: skip
    ax2.set_ylabel("peak von Mises at 10 deg [MPa]", color="tab:red")
    ax.set_title("Mesh convergence")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
