"""``sea-arm design arm ROBOT``: servo, threshold and spring per SEA joint, validated."""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import ConfigError
from .common import _out_arg, _warning_lines
from .spring import _stage_bars


def _names(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise ConfigError("--joints", text, "a comma-separated list of SEA joint names")
    return names


def cmd_design_arm(args) -> int:
    from ..armdesign.run import design_arm

    gestures = _names(args.gestures) or []
    if args.samples < 1 or args.samples > 100_000:
        raise ConfigError("--samples", args.samples, "an integer 1-100000")
    progress, close = _stage_bars(not args.json, prefix="design: ")
    try:
        with _warning_lines():
            record = design_arm(args.robot, Path(args.out), _names(args.joints), tuple(gestures),
                                args.samples, args.seed, args.workers, progress)  # fmt: skip
    finally:
        close()
    if args.json:
        print(json.dumps(record, indent=2))
        return 0 if record["safe"] else 1
    print(record["verdict"])
    print(
        "  joint            servo        tau0 [N m]  band [N m/deg]      chosen   FEA spring"
        "        print spread"
    )
    for joint, j in record["joints"].items():
        s = j["spring"]
        spread = s["tolerance_spread_percent"] or []
        spread = f"{spread[0]:+.0f} / {spread[1]:+.0f} %" if spread else "not analysed"
        print(f"  {joint:16s} {j['servo']:12s} {j['tau0_nm']:10.3g}  "
              f"{j['band_ks_nm_per_deg'][0]:.4g}-{j['band_ks_nm_per_deg'][1]:<10.4g} "
              f"{j['ks_nm_per_deg']:8.4g}   {s['ks_nm_per_deg']:.4g} "
              f"({s['ks_error_percent']:+.1f} %)   {spread}")  # fmt: skip
    for r in record.get("rounds", []):
        servos = ", ".join(f"{j} {m}" for j, m in r["servos"].items())
        after = (f"overloads on {', '.join(r['overloaded'])}" if r["overloaded"]
                 else "no overloads")  # fmt: skip
        print(f"  round {r['round']} ({servos}): {after}")
    for c in sorted(record["campaign"]["corners"].values(), key=lambda c: c["ks_scale"]):
        print(
            f"  campaign x{c['ks_scale']:g} ({c['kind']}): {c['safe']}/{c['rows']} safe, "
            f"{c['overloads']} overloads, {c['past_design']} past the design deflection, "
            f"{c['errors']} errors"
        )
    print(f"  {record['material_corners']}")
    for v in record["pfl"].values():
        print(f"  {v['line']}")
    print(
        f"results in {args.out}/: design.json, design.toml, report.html, springs/, "
        f"{Path(record['description']).name} (in {record['elapsed_s']:.0f} s)"
    )
    return 0 if record["safe"] else 1


def add_parser(sub, names: list[str]) -> None:
    design = sub.add_parser("design", help="design the SEAs of a whole arm")
    design_sub = design.add_subparsers(dest="design_command", required=True)
    arm = design_sub.add_parser(
        "arm",
        help="servo, threshold and spring per SEA joint, validated by a seeded campaign "
        "at the springs' print tolerances and the PFL of each gesture (about 10 min on 2 cores)",
        description="Servo, threshold and spring per SEA joint, validated by a seeded campaign "
        "at the springs' print tolerances and the PFL of each gesture. Takes about 10 minutes "
        "on 2 cores.",
    )
    arm.add_argument("robot", help="a built-in robot (arm) or the path of a robot.toml")
    arm.add_argument("--joints", help="comma-separated SEA joints to design (default: all)")
    arm.add_argument(
        "--gestures",
        default="handshake,wave",
        help="gestures whose untouched estimate sets tau0 and whose PFL is checked",
    )
    arm.add_argument(
        "--samples", type=int, default=500, help="people per print-tolerance corner (default 500)"
    )
    arm.add_argument("--seed", type=int, default=0, help="campaign seed (default 0)")
    arm.add_argument("--workers", type=int, help="campaign processes (default: the cores)")
    arm.add_argument("--out", type=_out_arg, required=True, help="results folder")
    arm.add_argument("--json", action="store_true", help="print design.json")
    arm.set_defaults(func=cmd_design_arm)
