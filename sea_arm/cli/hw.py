"""``sea-arm hw run|check|emulate``: the bench on Dynamixel servos."""

from __future__ import annotations

import json
import math
import signal
import sys
from pathlib import Path

from ..errors import ConfigError
from ..io.outputs import can_create_in, check_out_folder
from .common import DEFAULT_RUNS, _inputs, _out_arg, _positive, _terminate
from .run import _summary


def _hw_options(args):
    from ..hardware.session import HardwareOptions

    if args.protocol not in (1, 2):
        raise ConfigError("--protocol", args.protocol, "1 (MX firmware 1.0) or 2 (MX 2.0, X)")
    for key, value in (("--servo-id", args.servo_id), ("--zero-tick", args.zero_tick)):
        if not 0 <= value <= (252 if key == "--servo-id" else 4095):
            raise ConfigError(key, value, "0-252" if key == "--servo-id" else "0-4095")
    _positive("--latency-timer-ms", args.latency_timer_ms, 1000.0)
    counts = args.encoder_counts
    if counts is not None and not 16 <= counts <= 1 << 24:
        raise ConfigError("--encoder-counts", counts, "encoder counts per revolution, an "
                          "integer in 16..16777216 (a negative count reads the spring "
                          "inverted)")  # fmt: skip
    run_only = {}
    if hasattr(args, "no_watchdog"):  # hw run
        run_only = {"watchdog": not args.no_watchdog, "move_s": args.move_s,
                    "settle_s": args.settle_s}  # fmt: skip
    return HardwareOptions(port=args.port, baud=args.baud, protocol=args.protocol,
                           servo_id=args.servo_id, encoder=args.encoder,
                           encoder_counts_per_rev=args.encoder_counts, zero_tick=args.zero_tick,
                           latency_timer_ms=args.latency_timer_ms, **run_only)  # fmt: skip


def cmd_hw_run(args) -> int:
    """A bench scenario on the servos; the same results folder as a simulated run."""
    from ..hardware.run import run_on_hardware
    from ..hardware.session import HardwareLimitError
    from ..runner.run import build_config

    config = build_config(args.scenario, args.config, args.set or [], args.seed)
    if config.robot != "bench":
        raise ConfigError("SCENARIO", args.scenario, "a bench scenario (the bench robot)")
    _positive("--move-s", args.move_s, 60.0)
    if not (math.isfinite(args.settle_s) and 0 <= args.settle_s <= 60):
        raise ConfigError("--settle-s", args.settle_s, "a number of seconds in [0, 60]")
    options = _hw_options(args)
    out = Path(args.out) if args.out else DEFAULT_RUNS / f"hw-{args.scenario}"
    check_out_folder(out, inputs=_inputs(args.config, config))
    signal.signal(signal.SIGHUP, _terminate)  # a closed terminal stops the run as Ctrl-C does
    try:
        metrics = run_on_hardware(args.scenario, config, out, options)
    except HardwareLimitError as err:
        print(f"error: {err}; torque off; results in {out}/", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"interrupted: torque off; what was recorded is in {out}/", file=sys.stderr)
        return 130
    if not args.quiet:
        print(f"ran {args.scenario} on {args.port} (protocol {args.protocol})")
        print("\n".join(_summary({k: v for k, v in metrics.items() if k != "bus"}, out)))
        print(f"results in {out}/")
    from .run import _status

    return _status(metrics, out)


def cmd_hw_check(args) -> int:
    """Bus, IDs, models, registers: read and compared, nothing written."""
    from ..hardware.check import check_bench
    from ..runner.run import build_config

    config = build_config(args.scenario, args.config, args.set or [], None)
    report = check_bench(config, _hw_options(args))
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for name, device in report.get("devices", {}).items():
            print(f"  {name}: {device}")
        for name, value in report.get("registers", {}).items():
            print(f"  {name} = {value}")
        timer = report.get("latency_timer_ms")
        print(f"  latency timer: {timer} ms" if timer is not None else
              "  latency timer: not read (not a USB-serial adapter on Linux)")  # fmt: skip
        for note in report["notes"]:
            print(f"  {note}" if note.startswith("warning:") else f"  note: {note}")
        for problem in report["problems"]:
            print(f"  problem: {problem}")
        print("bench OK (nothing was written)" if report["ok"] else "bench NOT OK")
    return 0 if report["ok"] else 1


def cmd_hw_emulate(args) -> int:
    """The emulated bench on a pty, until Ctrl-C or SIGTERM."""
    import time

    from ..hardware.emulator import Emulator
    from ..runner.run import build_config

    config = build_config(args.scenario, args.config, args.set or [], args.seed)
    faults = {}
    for item in args.fault or []:
        name, _, rest = item.partition("=")
        value, _, at = rest.partition("@")
        try:
            faults[name] = (float(value), float(at or 0.0))
        except ValueError:
            raise ConfigError("--fault", item, "NAME=VALUE@SECONDS") from None
        if name not in ("temperature_c", "voltage_v"):
            raise ConfigError("--fault", item, "temperature_c=... or voltage_v=...")
        if not (all(map(math.isfinite, faults[name])) and faults[name][1] >= 0):
            raise ConfigError("--fault", item, "a finite VALUE at SECONDS >= 0 after the start")
    if not args.no_bus_encoder and args.encoder_id == args.servo_id:
        raise ConfigError("--encoder-id", args.encoder_id,
                          f"an ID other than the servo's ({args.servo_id})")  # fmt: skip
    if args.status is not None:
        status = Path(args.status)
        if status.is_dir() or not status.parent.is_dir() or not can_create_in(status.parent):
            raise ConfigError("--status", args.status,
                              "a file path in an existing, writable folder")  # fmt: skip
    try:
        encoder_id = None if args.no_bus_encoder else args.encoder_id
        emulator = Emulator(config, args.protocol, args.servo_id, encoder_id, args.serial_encoder,
                            status_path=args.status, faults=faults)  # fmt: skip
    except ValueError as err:
        raise ConfigError("SCENARIO", args.scenario, str(err)) from None
    with emulator:
        print(f"port: {emulator.port}", flush=True)
        if emulator.line_port:
            print(f"encoder port: {emulator.line_port}", flush=True)
        try:
            while True:
                time.sleep(0.2)
        except KeyboardInterrupt:
            return 0


def _add_hw_parser(sub, names: list[str]) -> None:
    hw = sub.add_parser("hw", help="the bench on real (or emulated) Dynamixel servos")
    hw_sub = hw.add_subparsers(dest="hw_command", required=True)

    def bus_options(p, run: bool) -> None:
        p.add_argument("--port", required=True, help="serial port, e.g. /dev/ttyUSB0 (or the "
                       "emulator's /dev/pts/N)")  # fmt: skip
        p.add_argument("--baud", type=int, default=1_000_000, help="baud rate (default 1000000)")
        p.add_argument("--protocol", type=int, default=1, choices=[1, 2],
                       help="1: MX firmware 1.0 (default); 2: MX 2.0 / X-series")  # fmt: skip
        p.add_argument("--servo-id", type=int, default=1, help="the servo's ID (default 1)")
        p.add_argument("--encoder", default="dynamixel:2",
                       help="spring encoder: dynamixel:ID (default dynamixel:2) or "
                       "serial:PORT@BAUD (one signed count per line)")  # fmt: skip
        p.add_argument("--encoder-counts", type=int,
                       help="encoder counts per revolution (default: sensors."
                       "encoder_resolution_deg, 1200 for 0.3 deg)")  # fmt: skip
        p.add_argument("--zero-tick", type=int, default=1024,
                       help="the servo tick of the joint's zero (default 1024)")  # fmt: skip
        p.add_argument("--latency-timer-ms", type=float, default=16.0, metavar="MS",
                       help="the USB adapter's latency timer the wait for a status "
                       "packet allows for (default 16, dynamixel-sdk's; a busy host needs "
                       "more)")  # fmt: skip
        p.add_argument("--config", help="TOML file laid over the defaults (e.g. identified.toml)")
        p.add_argument("--set", action="append", metavar="KEY=VALUE",
                       help="override one key (repeatable)")  # fmt: skip

    run = hw_sub.add_parser("run", help="run a bench scenario on the servos")
    run.add_argument("scenario", choices=["bench-fixed", "bench-sine", "bench-sine-disturbed"],
                     metavar="SCENARIO",
                     help="bench-fixed, bench-sine or bench-sine-disturbed")  # fmt: skip
    bus_options(run, True)
    run.add_argument("--seed", type=int, help="random seed (default 0)")
    run.add_argument("--out", type=_out_arg, help="results folder (default runs/hw-SCENARIO)")
    run.add_argument("--no-watchdog", action="store_true",
                     help="no torque-off watchdog (a SIGKILL then leaves torque on)")  # fmt: skip
    run.add_argument("--move-s", type=float, default=2.0,
                     help="time to move to the start pose [s] (default 2)")  # fmt: skip
    run.add_argument("--settle-s", type=float, default=1.0,
                     help="held at the start pose before the scenario [s] (default 1)")  # fmt: skip
    run.add_argument("--quiet", action="store_true", help="no summary")
    run.set_defaults(func=cmd_hw_run)

    check = hw_sub.add_parser("check", help="check bus, IDs, models, registers; writes nothing")
    check.add_argument("--scenario", default="bench-fixed", choices=names, metavar="SCENARIO",
                       help="the configuration to compare with (default bench-fixed)")  # fmt: skip
    bus_options(check, False)
    check.add_argument("--json", action="store_true", help="print the report as JSON")
    check.set_defaults(func=cmd_hw_check)

    emu = hw_sub.add_parser("emulate", help="an emulated bench on a pseudo-terminal (for tests "
                            "and trying hw run without servos)")  # fmt: skip
    emu.add_argument("scenario", nargs="?", default="bench-fixed", metavar="SCENARIO",
                     choices=["bench-fixed", "bench-sine", "bench-sine-disturbed"],
                     help="whose pushes the emulated person makes (bench-fixed)")  # fmt: skip
    emu.add_argument("--protocol", type=int, default=1, choices=[1, 2], help="1 or 2")
    emu.add_argument("--servo-id", type=int, default=1, help="the servo's ID (default 1)")
    emu.add_argument("--encoder-id", type=int, default=2, help="the encoder's ID (default 2)")
    emu.add_argument("--no-bus-encoder", action="store_true", help="no encoder on the bus")
    emu.add_argument("--serial-encoder", action="store_true",
                     help="also print the encoder's counts on a second pty")  # fmt: skip
    emu.add_argument("--status", help="a JSON file the emulator rewrites every 20 ms")
    emu.add_argument("--fault", action="append", metavar="NAME=VALUE@SECONDS",
                     help="e.g. temperature_c=90@2 (scenario time)")  # fmt: skip
    emu.add_argument("--config", help="TOML file laid over the defaults (the emulated plant)")
    emu.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override one key, e.g. plant.ks_scale=1.1 (repeatable)")  # fmt: skip
    emu.add_argument("--seed", type=int, help="random seed (default 0)")
    emu.set_defaults(func=cmd_hw_emulate)


def add_parser(sub, names: list[str]) -> None:
    _add_hw_parser(sub, names)
