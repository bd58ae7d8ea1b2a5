"""``sea-arm spring design`` and ``sea-arm spring analyse``: run the sweep or one geometry, then
write the design's folder (spring.toml, curve.csv, spring.stl, sweep.csv, figures).

The torque-deflection curve is the linear FEA's, T = Ks theta, tabulated from 0 to the stop
angle; its R^2 is that of the least-squares line through it, as the paper's Fig. 5 reports.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from ..errors import DesignError
from ..io.outputs import check_out_folder, staged_folder
from .choose import choose
from .fea import TorsionResult, analyse_torsion
from .files import extrude_to_triangles, write_curve_csv, write_stl, write_sweep_csv, write_toml
from .geometry import SpringGeometry
from .material import Material
from .mesh import mesh_spring_2d
from .mounting import mount_record, mounted
from .sweep import DesignTarget, SweepConfig, ranked, sweep
from .tolerance import print_tolerances

STOP_DEFLECTION_DEG = 12.0  # the curve's range: SpringConfig.hard_stop_deg's default [deg]
CURVE_STEP_DEG = 0.5  # [deg]
STL_ELEMENT_SIZE_M = 1.5e-3  # surface triangles of the printable file (curvature-refined) [m]


def material_to_file(material: Material) -> dict:
    return {
        "name": material.name,
        "youngs_modulus_mpa": material.youngs_modulus_pa / 1e6,
        "poisson_ratio": material.poisson_ratio,
        "density_kg_per_m3": material.density_kg_per_m3,
        "effective_modulus_factor": material.effective_modulus_factor,
        "yield_stress_mpa": material.yield_stress_pa / 1e6,
        "safety_factor": material.safety_factor,
        "allowable_stress_mpa": material.allowable_stress_pa / 1e6,
    }


def material_from_file(data: dict) -> Material:
    base = Material()
    known = material_to_file(base)
    for key, value in data.items():
        if key not in known:
            raise DesignError(f"material.{key}={value!r}: unknown key; expected one of "
                              f"{', '.join(known)}")  # fmt: skip
    get = {**known, **data}
    bounds = {"youngs_modulus_mpa": (0.0, 1e6), "poisson_ratio": (0.0, 0.5),
              "density_kg_per_m3": (0.0, 1e5), "effective_modulus_factor": (0.0, 10.0),
              "yield_stress_mpa": (0.0, 1e4), "safety_factor": (0.0, 100.0)}  # fmt: skip
    for key, (low, high) in bounds.items():
        value = get[key]
        if (isinstance(value, bool) or not isinstance(value, (int, float))
                or not math.isfinite(value) or not low < value <= high):  # fmt: skip
            raise DesignError(f"material.{key}={value!r}: a number in ({low:g}, {high:g}]")
    return Material(
        name=str(get["name"]),
        youngs_modulus_pa=float(get["youngs_modulus_mpa"]) * 1e6,
        poisson_ratio=float(get["poisson_ratio"]),
        density_kg_per_m3=float(get["density_kg_per_m3"]),
        effective_modulus_factor=float(get["effective_modulus_factor"]),
        yield_stress_pa=float(get["yield_stress_mpa"]) * 1e6,
        safety_factor=float(get["safety_factor"]),
    )


def linear_r2(x: np.ndarray, y: np.ndarray) -> float:
    """Coefficient of determination of the least-squares line through (x, y)."""
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    total = float(((y - y.mean()) ** 2).sum())
    return 1.0 - float(residual @ residual) / total


def summarise(
    geometry: SpringGeometry,
    material: Material,
    result: TorsionResult,
    max_torque_nm: float,
    target_nm_per_rad: float | None,
    design_deflection_deg: float = 10.0,
) -> dict:
    """The spring.toml structure of an analysed geometry."""
    ks = result.stiffness_nm_per_rad
    deflection_deg = np.arange(0.0, STOP_DEFLECTION_DEG + 1e-9, CURVE_STEP_DEG)
    torque = ks * np.radians(deflection_deg)
    in_range = deflection_deg <= design_deflection_deg + 1e-9
    at_torque = max_torque_nm / ks
    peak = result.peak_von_mises_pa(max(at_torque, math.radians(design_deflection_deg)))
    out = {
        "design": {
            "max_torque_nm": max_torque_nm,
            "design_deflection_deg": design_deflection_deg,
            "model": "linear elasticity, plane stress x thickness, P2 triangles (scikit-fem)",
        },
        "geometry": geometry.to_file_dict(),
        "material": material_to_file(material),
        "result": {
            "ks_nm_per_deg": ks * math.pi / 180.0,
            "ks_nm_per_rad": ks,
            "r2": linear_r2(deflection_deg[in_range], torque[in_range]),
            "peak_von_mises_mpa": peak / 1e6,
            "allowable_stress_mpa": material.allowable_stress_pa / 1e6,
            "stress_ok": bool(peak <= material.allowable_stress_pa),
            "deflection_at_max_torque_deg": math.degrees(at_torque),
            "mass_kg": result.mass_kg,
            "inertia_kg_m2": result.inertia_kg_m2,
            "elements": result.elements,
        },
        "curve": {"deflection_deg": deflection_deg.tolist(), "torque_nm": torque.tolist()},
    }
    if target_nm_per_rad is not None:
        out["design"]["target_ks_nm_per_deg"] = target_nm_per_rad * math.pi / 180.0
        out["result"]["ks_error_percent"] = 100.0 * (ks - target_nm_per_rad) / target_nm_per_rad
    return out


def write_design_folder(
    out: Path,
    geometry: SpringGeometry,
    material: Material,
    result: TorsionResult,
    record: dict,
    rows: list[dict] | None = None,
) -> list[str]:
    """Write the folder whole (staged beside it, replacing it only when complete); returns the
    file names."""
    with staged_folder(out) as stage:
        _write_design(stage, geometry, material, result, record, rows)
    return sorted(p.name for p in out.iterdir() if not p.name.startswith("."))


def _write_design(out, geometry, material, result, record, rows) -> None:
    from .figures import stress_figure, torque_deflection_figure

    write_toml(out / "spring.toml", record)
    curve = record["curve"]
    write_curve_csv(out / "curve.csv", curve["deflection_deg"], curve["torque_nm"])
    surface = mesh_spring_2d(geometry, STL_ELEMENT_SIZE_M)
    write_stl(out / "spring.stl", *extrude_to_triangles(surface.points_m, surface.triangles,
                                                        geometry.thickness_m))  # fmt: skip
    if rows is not None:
        write_sweep_csv(out / "sweep.csv", rows)
    stress_figure(result, record, out / "stress.png")
    torque_deflection_figure(record, out / "torque_deflection.png")


def design(
    target: DesignTarget,
    out: Path,
    material: Material | None = None,
    config: SweepConfig | None = None,
    progress=None,
    mount: str | None = None,
    calibration: dict | None = None,
) -> dict:
    """The paper's procedure: sweep, pick the finalists, analyse them on the design mesh and at
    print tolerances (:mod:`sea_arm.design.choose`), write ``out``. ``mount``: a servo model
    whose horn the hub carries (and the output's screws in the ring); None: a bare annulus of
    the target's inner diameter. ``progress(stage, done, total)``."""
    check_out_folder(out)  # before the sweep, not after it
    material = material or Material()
    config = config or SweepConfig()
    base = SpringGeometry(outer_diameter_m=target.outer_diameter_m,
                          inner_diameter_m=target.inner_diameter_m)  # fmt: skip
    if mount is not None:
        base = mounted(base, mount)
    start = time.perf_counter()

    def stage(name):
        return None if progress is None else (lambda done, total: progress(name, done, total))

    try:
        rows, _ = sweep(target, material, config, base, stage("sweep"))
    except DesignError as err:
        rows = getattr(err, "rows", None)
        if rows is None:
            raise
        with staged_folder(out) as folder:
            write_sweep_csv(folder / "sweep.csv", rows)
        raise DesignError(f"{err} (every design swept: {out / 'sweep.csv'})") from None
    geometry, result, tolerance, choice = choose(ranked(rows), target, material, config,
                                                 stage("finalists"))  # fmt: skip
    deflection_deg = math.degrees(config.design_deflection_rad)
    record = summarise(geometry, material, result, target.max_torque_nm,
                       target.stiffness_nm_per_rad, deflection_deg)  # fmt: skip
    record["tolerance"] = tolerance
    record["choice"] = choice
    if mount is not None:
        record["mount"] = mount_record(mount)
    if calibration is not None:
        record["calibration"] = calibration
    record["design"]["swept"] = len(rows)
    record["design"]["feasible"] = sum(r["status"] == "feasible" for r in rows)
    record["design"]["sweep_s"] = round(time.perf_counter() - start, 1)
    files = write_design_folder(out, geometry, material, result, record, rows)
    record["files"] = files
    return record


def analyse(path: Path, out: Path | None, max_torque_nm: float | None) -> dict:
    """One geometry from a TOML file with a [geometry] table (and optional [material])."""
    import tomllib

    try:
        data = tomllib.loads(Path(path).read_text())
    except FileNotFoundError:
        raise DesignError(f"geometry file {str(path)!r}: no such file") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise DesignError(f"geometry file {str(path)!r}: not readable TOML ({err})") from None
    if not isinstance(data.get("geometry"), dict):
        raise DesignError(f"geometry file {str(path)!r}: expected a [geometry] table")
    geometry = SpringGeometry.from_file_dict(data["geometry"])
    geometry.check()
    if out is not None:
        check_out_folder(out, inputs=[path])
    material = material_from_file(data.get("material", {}))
    torque = max_torque_nm
    if torque is None:
        torque = float(data.get("design", {}).get("max_torque_nm", 0.64))  # paper, Table 2
    result = analyse_torsion(geometry, material)
    target = data.get("design", {}).get("target_ks_nm_per_deg")
    record = summarise(geometry, material, result, torque,
                       None if target is None else target * 180.0 / math.pi)  # fmt: skip
    record["tolerance"] = print_tolerances(geometry, material, result.stiffness_nm_per_rad)
    if out is not None:
        record["files"] = write_design_folder(out, geometry, material, result, record)
    return record


def convergence(path: Path, out: Path, refinements=(0.5, 1.0, 2.0, 4.0), solid: bool = False):
    """Mesh-convergence study (and optionally the 3D comparison) of a geometry file's spring;
    writes ``out/convergence.json`` and ``out/convergence.png``."""
    import json

    import tomllib

    from .fea import compare_3d, convergence_study, design_element_size_m
    from .figures import convergence_figure

    try:
        data = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise DesignError(f"geometry file {str(path)!r}: not readable TOML ({err})") from None
    if not isinstance(data.get("geometry"), dict):
        raise DesignError(f"geometry file {str(path)!r}: expected a [geometry] table")
    geometry = SpringGeometry.from_file_dict(data["geometry"])
    geometry.check()
    material = material_from_file(data.get("material", {}))
    check_out_folder(out, inputs=[path])
    rows = convergence_study(geometry, material, refinements)
    report = {"geometry": geometry.to_file_dict(), "convergence": rows}
    if solid:
        size = design_element_size_m(geometry, 2.0 / 3.0)
        report["solid_comparison"] = compare_3d(geometry, material, size)
    with staged_folder(out) as stage:
        (stage / "convergence.json").write_text(json.dumps(report, indent=2))
        convergence_figure(rows, stage / "convergence.png")
    return report
