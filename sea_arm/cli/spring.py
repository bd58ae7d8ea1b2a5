"""``sea-arm spring design|analyse|convergence``: TPU torsional springs."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..errors import ConfigError
from .common import _out_arg, _positive


def _print_design(record: dict, out, as_json: bool) -> None:
    shown = {k: v for k, v in record.items() if k != "curve"}
    if as_json:
        print(json.dumps(shown, indent=2))
        return
    g, r = record["geometry"], record["result"]
    error = f" ({r['ks_error_percent']:+.2f} % from the target)" if "ks_error_percent" in r else ""
    print(
        f"{g['family']}: {g['spires']} spires, coil {g['coil_thickness_mm']:.2f} mm, thickness "
        f"{g['thickness_mm']:.2f} mm, shape angle {g['sweep_angle_deg']:.1f} deg"
    )
    print(f"  Ks {r['ks_nm_per_deg']:.4f} N m/deg{error}, R2 {r['r2']:.4f}")
    print(
        f"  peak von Mises {r['peak_von_mises_mpa']:.2f} MPa (allowable "
        f"{r['allowable_stress_mpa']:.2f} MPa), {r['deflection_at_max_torque_deg']:.2f} deg at "
        f"{record['design']['max_torque_nm']:.3g} N m"
    )
    print(f"  mass {r['mass_kg'] * 1e3:.1f} g, inertia {r['inertia_kg_m2']:.3e} kg m^2")
    if "tolerance" in record:
        from ..design.tolerance import tolerance_line

        print(f"  {tolerance_line(record['tolerance'])}")
    if "choice" in record:
        c = record["choice"]
        met = "within" if c["spread_limit_met"] else "NOT within"
        worst = c["worst_spread_percent"]
        worst = f"{worst:.1f} %" if worst >= 0 else "not analysed"
        print(
            f"  chosen of {len(c['finalists'])} finalist(s): worst print-tolerance corner "
            f"{worst}, {met} the {c['spread_limit_percent']:g} % limit"
        )
    if "mount" in record:
        m = record["mount"]
        note = "" if m["verified"] else " (pattern not verified against a drawing)"
        print(
            f"  mounts on the {m['servo']} horn {m['horn']}: {m['horn_screws']}; "
            f"{m['output_screws']}{note}"
        )
    if "calibration" in record:
        c = record["calibration"]
        print(
            f"  calibrated: measured Ks {c['measured_ks_nm_per_deg']:.4f} vs FEA "
            f"{c['printed_fea_ks_nm_per_deg']:.4f} N m/deg -> modulus factor "
            f"{c['modulus_factor']:.3f}"
        )
    if "sweep_s" in record["design"]:
        d = record["design"]
        print(
            f"  swept {d['swept']} designs ({d['feasible']} feasible), designed in "
            f"{d['sweep_s']:.0f} s"
        )
    if out is not None:
        print(f"results in {out}/: {', '.join(record['files'])}")


def _check_design_options(args) -> None:
    """`spring design`'s options, one line naming the option (before the sweep)."""
    for key, value, high in (("--target-ks-nm-per-deg", args.target_ks_nm_per_deg, 100.0),
                             ("--max-torque-nm", args.max_torque_nm, 200.0),
                             ("--od-mm", args.od_mm, 500.0), ("--id-mm", args.id_mm, 500.0),
                             ("--modulus-factor", args.modulus_factor, 10.0)):  # fmt: skip
        _positive(key, value, high)
    if args.thickness_mm is not None:
        _positive("--thickness-mm", args.thickness_mm, 200.0)
    if args.id_mm >= args.od_mm:
        raise ConfigError("--id-mm", args.id_mm, f"less than --od-mm ({args.od_mm:g} mm)")
    low, high = args.spires
    if not 2 <= low <= high <= 40:
        raise ConfigError("--spires", f"{low} {high}", "MIN MAX with 2 <= MIN <= MAX <= 40")
    first, last, step = args.coil_mm
    if not (all(map(math.isfinite, args.coil_mm)) and 0 < first <= last and step > 0):
        raise ConfigError("--coil-mm", " ".join(f"{v:g}" for v in args.coil_mm),
                          "MIN MAX STEP in mm with 0 < MIN <= MAX and STEP > 0")  # fmt: skip
    from ..design.geometry import SpringGeometry

    fields = SpringGeometry.__dataclass_fields__
    hub_mm, ring_mm = (1e3 * fields[k].default for k in ("hub_rim_m", "ring_rim_m"))
    largest = args.od_mm - 2 * (hub_mm + ring_mm) - 4 * first
    if args.id_mm > largest:  # no design of the sweep fits: say so now, not after sweeping
        raise ConfigError("--id-mm", args.id_mm, f"at most {largest:g} mm with --od-mm "
                          f"{args.od_mm:g}: the hub and ring rims ({hub_mm:g} + {ring_mm:g} "
                          f"mm) and two coils of {first:g} mm must fit between the "
                          "diameters")  # fmt: skip
    count = (high - low + 1) * (int(round((last - first) / step)) + 1)
    if count > 2000:
        raise ConfigError("--coil-mm", " ".join(f"{v:g}" for v in args.coil_mm),
                          f"at most 2000 designs per family ({count} asked)")  # fmt: skip


def _stage_bars(enabled: bool, prefix: str = "spring "):
    """A progress callback (stage, done, total) drawing one tqdm bar per stage on stderr, and a
    function closing them."""
    bars: dict = {}

    def progress(stage: str, done: int, total: int) -> None:
        if not enabled:
            return
        if stage not in bars:
            from tqdm import tqdm

            for other in bars.values():
                other.close()
            unit = {"finalists": "finalist", "servos": "joint",
                    "untouched gestures": "gesture"}.get(stage, "design")  # fmt: skip
            if stage.startswith("campaign"):
                unit = "run"
            bars[stage] = tqdm(desc=f"{prefix}{stage}", unit=unit, file=sys.stderr, leave=False)
        bar = bars[stage]
        bar.total = total
        bar.update(done - bar.n)  # redrawn at most every 0.1 s

    def close() -> None:
        for bar in bars.values():
            bar.close()

    return progress, close


def cmd_spring_design(args) -> int:
    import math

    from ..design.calibrate import calibration
    from ..design.material import Material
    from ..design.mounting import mount_for
    from ..design.procedure import design
    from ..design.sweep import DesignTarget, SweepConfig

    calibrated = None
    if args.calibrate is not None or args.printed is not None:
        if args.calibrate is None or args.printed is None:
            raise ConfigError(
                "--calibrate",
                args.calibrate,
                "an identified.toml together with "
                "--printed SPRING_TOML (the design that was printed and measured)",
            )
        if args.modulus_factor is not None:
            raise ConfigError("--modulus-factor", args.modulus_factor,
                              "no factor with --calibrate: the measurement sets it")  # fmt: skip
        calibrated = calibration(Path(args.calibrate), Path(args.printed))
        args.target_ks_nm_per_deg = args.target_ks_nm_per_deg or calibrated["target_ks_nm_per_deg"]
        args.max_torque_nm = args.max_torque_nm or calibrated["max_torque_nm"]
    for key in ("target_ks_nm_per_deg", "max_torque_nm"):
        if getattr(args, key) is None:
            raise ConfigError("--" + key.replace("_", "-"), None,
                              "a number (or --calibrate with --printed, which takes the printed "
                              "design's)")  # fmt: skip
    servo = None if args.servo == "none" else args.servo
    if servo is not None:
        mount_for(servo)
        if args.id_mm is not None:
            raise ConfigError(
                "--id-mm",
                args.id_mm,
                f"no inner diameter with --servo {servo}: "
                "the horn sets the bore (or --servo none for a bare annulus)",
            )
    args.id_mm = 25.0 if args.id_mm is None else args.id_mm
    if args.modulus_factor is None:
        args.modulus_factor = 1.0 if calibrated is None else calibrated["modulus_factor"]
    _check_design_options(args)
    target = DesignTarget(
        stiffness_nm_per_rad=args.target_ks_nm_per_deg * 180.0 / math.pi,
        max_torque_nm=args.max_torque_nm,
        outer_diameter_m=args.od_mm / 1e3,
        inner_diameter_m=args.id_mm / 1e3,
        thickness_m=None if args.thickness_mm is None else args.thickness_mm / 1e3,
    )
    config = SweepConfig(
        families=tuple(args.family or SweepConfig().families),
        spires=tuple(range(args.spires[0], args.spires[1] + 1)),
        coil_thickness_m=tuple(
            round(args.coil_mm[0] + k * args.coil_mm[2], 6) / 1e3
            for k in range(int(round((args.coil_mm[1] - args.coil_mm[0]) / args.coil_mm[2])) + 1)
        ),
    )
    material = Material(effective_modulus_factor=args.modulus_factor)
    if calibrated is not None:
        material = calibrated["material"]
    progress, close = _stage_bars(not args.json)
    try:
        record = design(
            target,
            Path(args.out),
            material,
            config,
            progress,
            mount=servo,
            calibration=None if calibrated is None else calibrated["record"],
        )
    finally:
        close()
    _print_design(record, args.out, args.json)
    return 0


def cmd_spring_analyse(args) -> int:
    from ..design.procedure import analyse

    out = Path(args.out) if args.out else None
    if args.max_torque_nm is not None:
        _positive("--max-torque-nm", args.max_torque_nm, 200.0)
    record = analyse(Path(args.geometry), out, args.max_torque_nm)
    _print_design(record, out, args.json)
    return 0


def cmd_spring_convergence(args) -> int:
    from ..design.procedure import convergence

    report = convergence(Path(args.geometry), Path(args.out), solid=args.solid)
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    print("refinement  size [mm]  triangles  Ks [N m/deg]  change [%]  peak vM at 10 deg [MPa]")
    for row in report["convergence"]:
        change = "" if row["change_percent"] is None else f"{row['change_percent']:+.3f}"
        print(f"{row['refinement']:10.2f} {row['element_size_mm']:10.3f} {row['elements']:10d} "
              f"{row['ks_nm_per_deg']:13.5f} {change:>11s} "
              f"{row['peak_von_mises_mpa_at_10_deg']:12.3f}")  # fmt: skip
    if "solid_comparison" in report:
        c = report["solid_comparison"]
        print(f"plane stress {c['ks_plane_stress_nm_per_deg']:.5f} vs solid "
              f"{c['ks_solid_nm_per_deg']:.5f} N m/deg ({c['difference_percent']:+.2f} %, "
              f"{c['tetrahedra']} P2 tetrahedra)")  # fmt: skip
    print(f"results in {args.out}/: convergence.json, convergence.png")
    return 0


def _add_spring_parser(sub) -> None:
    spring = sub.add_parser("spring", help="design or analyse a TPU torsional spring (FEA)")
    spring_sub = spring.add_subparsers(dest="spring_command", required=True)
    des = spring_sub.add_parser(
        "design",
        help="the paper's design sweep (Table 3) for a target stiffness; takes "
        "about a minute on 2 cores (the sweep, then the finalists at print tolerances)",
        description="The paper's design sweep (Table 3) for a target stiffness. Takes about a "
        "minute on 2 cores: the sweep, then the finalists at print tolerances.",
    )
    des.add_argument("--target-ks-nm-per-deg", type=float,
                     help="stiffness to reach [N m/deg] (paper: 0.064)")  # fmt: skip
    des.add_argument("--max-torque-nm", type=float,
                     help="torque at the design deflection [N m] (paper: 0.64)")  # fmt: skip
    des.add_argument(
        "--servo",
        default="MX-28",
        help="servo whose horn pattern the hub carries, its output screws in the "
        "ring (default MX-28, the paper's; 'none': a bare annulus of --id-mm)",
    )
    des.add_argument("--od-mm", type=float, default=70.0, help="outer diameter (paper: 70)")
    des.add_argument("--id-mm", type=float,
                     help="inner diameter with --servo none (paper: 25)")  # fmt: skip
    des.add_argument(
        "--thickness-mm", type=float, help="fix the axial thickness (default: chosen, 3-20 mm)"
    )
    des.add_argument("--family", action="append", choices=["s-curve", "spiral"],
                     help="arm shapes to sweep (repeatable; default both)")  # fmt: skip
    des.add_argument("--spires", type=int, nargs=2, default=[6, 10], metavar=("MIN", "MAX"),
                     help="spire counts to sweep (Table 3: 6-10)")  # fmt: skip
    des.add_argument("--coil-mm", type=float, nargs=3, default=[2.0, 4.0, 0.4],
                     metavar=("MIN", "MAX", "STEP"), help="coil thickness (Table 3)")  # fmt: skip
    des.add_argument("--modulus-factor", type=float,
                     help="effective-modulus factor for infill/anisotropy (default 1)")  # fmt: skip
    des.add_argument(
        "--calibrate",
        metavar="IDENTIFIED_TOML",
        help="a bench identification of a printed spring (sea-arm identify): its "
        "measured Ks re-derives the printed material's modulus (with --printed)",
    )
    des.add_argument(
        "--printed",
        metavar="SPRING_TOML",
        help="the spring.toml of the design that was printed and measured",
    )
    des.add_argument(
        "--out", type=_out_arg, required=True, help="folder for spring.toml, spring.stl, ..."
    )
    des.add_argument("--json", action="store_true", help="print the result as JSON")
    des.set_defaults(func=cmd_spring_design)
    ana = spring_sub.add_parser("analyse", help="FEA of one geometry ([geometry] table)")
    ana.add_argument("geometry", help="TOML file with a [geometry] table, e.g. a spring.toml")
    ana.add_argument("--max-torque-nm", type=float, help="load case (default: the file's, 0.64)")
    ana.add_argument(
        "--out", type=_out_arg, help="also write spring.toml, spring.stl and figures here"
    )
    ana.add_argument("--json", action="store_true", help="print the result as JSON")
    ana.set_defaults(func=cmd_spring_analyse)
    conv = spring_sub.add_parser("convergence", help="mesh-convergence study of one geometry")
    conv.add_argument("geometry", help="TOML file with a [geometry] table, e.g. a spring.toml")
    conv.add_argument(
        "--out", type=_out_arg, required=True, help="folder for convergence.json and .png"
    )
    conv.add_argument("--solid", action="store_true", help="also compare with a 3D solid model")
    conv.add_argument("--json", action="store_true", help="print the study as JSON")
    conv.set_defaults(func=cmd_spring_convergence)


def add_parser(sub, names: list[str]) -> None:
    _add_spring_parser(sub)
