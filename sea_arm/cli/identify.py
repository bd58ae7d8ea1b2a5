"""``sea-arm identify``: fits from a bench recording."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

from ..errors import ConfigError
from ..io.outputs import check_out_folder
from .common import DEFAULT_RUNS, _out_arg, _positive


def cmd_identify(args) -> int:
    """Fit the spring and the servo from a bench recording; write a --config TOML, a JSON, a
    figure."""
    from ..identify.procedure import identify
    from ..identify.recording import BenchFacts, read_recording
    from ..identify.report import plain, to_json, write
    from ..io.outputs import staged_folder

    if args.replicates < 10 or args.replicates > 10_000:
        raise ConfigError("--replicates", args.replicates, "an integer in 10..10000")
    if args.seed < 0:
        raise ConfigError("--seed", args.seed, "an integer >= 0")
    _positive("--lever-m", args.lever_m, 1.0)
    _positive("--supply-v", args.supply_v, 14.8)
    if not 1 <= args.p_gain <= 254:
        raise ConfigError("--p-gain", args.p_gain, "the P Gain register written: 1..254")
    if not 1 <= args.torque_limit <= 1023:
        raise ConfigError("--torque-limit", args.torque_limit,
                          "the Torque Limit register written: 1..1023")  # fmt: skip
    if not (math.isfinite(args.design_deflection_deg) and 0 < args.design_deflection_deg <= 90):
        raise ConfigError("--design-deflection-deg", args.design_deflection_deg,
                          "an angle in (0, 90] deg")  # fmt: skip
    if not (math.isfinite(args.hard_stop_deg) and args.hard_stop_deg >= args.design_deflection_deg
            and args.hard_stop_deg <= 180):  # fmt: skip
        raise ConfigError("--hard-stop-deg", args.hard_stop_deg,
                          f"an angle from the design deflection ({args.design_deflection_deg:g} "
                          "deg) to 180 deg")  # fmt: skip
    facts = BenchFacts(joint=args.joint or "bench", servo_model=args.servo_model,
                       supply_v=args.supply_v, p_gain=args.p_gain, torque_limit=args.torque_limit,
                       design_deflection_rad=math.radians(args.design_deflection_deg),
                       hard_stop_rad=math.radians(args.hard_stop_deg))  # fmt: skip
    recording = read_recording(args.log, args.joint, facts, args.lever_m)
    out = Path(args.out) if args.out else DEFAULT_RUNS / f"identify-{Path(args.log).stem}"
    check_out_folder(out, inputs=[args.log])
    ident = identify(recording, args.seed, args.replicates)
    if not plain(to_json(ident))["identified"]:  # nothing a --config could use: write nothing
        print(f"identified nothing from {recording.source}; nothing written:", file=sys.stderr)
        for why in ident.missing:
            print(f"  not identified: {why}", file=sys.stderr)
        return 1
    with staged_folder(out) as stage:
        files = write(ident, stage)
    summary = plain(to_json(ident))
    summary["files"] = [str(out / f) for f in files]
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    found = summary["identified"]
    print(
        f"identified the {summary['joint']} SEA from {recording.source} "
        f"({summary['recording']['samples']} samples at {recording.rate_hz:.0f} Hz)"
    )
    rows = (("ks_nm_per_deg", "Ks [N m/deg]"), ("damping_nm_s_per_rad", "damping [N m s/rad]"),
            ("p_gain", "P gain [register]"), ("torque_cap_nm", "torque cap [N m]"))  # fmt: skip
    for key, label in rows:
        if key in found:
            e = found[key]
            print(f"  {label:22s} {e['value']:.5g}  [{e['low']:.5g}, {e['high']:.5g}]")
    for why in summary["missing"]:
        print(f"  not identified: {why}")
    for text in summary["warnings"]:
        print(f"  warning: {text}")
    print(f"results in {out}/: {', '.join(files)} (give identified.toml to --config)")
    return 0


def _add_identify_parser(sub) -> None:
    ide = sub.add_parser(
        "identify",
        help="fit Ks, damping, P gain and torque cap from a bench recording",
        description="Fit Ks, damping, P gain, torque cap, latency, friction and backlash from a "
        "bench recording (about 20 s for bench-identify's).",
    )
    ide.add_argument("log", metavar="LOG",
                     help="a run folder (log.npz + config.toml, e.g. of bench-identify) or a CSV "
                     "file (time_s, goal_deg, servo_deg, spring_deg[, applied_torque_nm | "
                     "mass_g]; see the README)")  # fmt: skip
    ide.add_argument("--out", type=_out_arg, help="results folder (default runs/identify-NAME)")
    ide.add_argument("--json", action="store_true", help="print the results as JSON")
    ide.add_argument("--joint", help="the SEA to identify (default: the run's, or bench)")
    ide.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    ide.add_argument("--replicates", type=int, default=200,
                     help="bootstrap replicates of the damping fit (default 200)")  # fmt: skip
    csv_opts = ide.add_argument_group("a CSV's bench (a run folder carries its own)")
    csv_opts.add_argument("--servo-model", default="MX-28", choices=["MX-28", "MX-64", "MX-106"],
                          help="the servo (default MX-28)")  # fmt: skip
    csv_opts.add_argument("--supply-v", type=float, default=12.0, help="supply voltage [V]")
    csv_opts.add_argument("--p-gain", type=int, default=32, help="P Gain register written")
    csv_opts.add_argument("--torque-limit", type=int, default=374,
                          help="Torque Limit register written")  # fmt: skip
    csv_opts.add_argument("--design-deflection-deg", type=float, default=10.0,
                          help="the spring's design deflection (Ks is fitted inside)")  # fmt: skip
    csv_opts.add_argument("--hard-stop-deg", type=float, default=12.0,
                          help="where the spring's coils touch (for the model replay)")  # fmt: skip
    csv_opts.add_argument("--lever-m", type=float, default=0.05,
                          help="radius a mass_g column hangs at [m] (default 0.05)")  # fmt: skip
    ide.set_defaults(func=cmd_identify)


def add_parser(sub, names: list[str]) -> None:
    _add_identify_parser(sub)
