"""``sea-arm``: list and run scenarios, run the benchmark, run the demo, design a spring.

Errors a user can fix (bad keys, values, files) are printed as one line, ``error: ...``, with exit
status 2 and no traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shlex
import signal
import sys
import threading
from pathlib import Path

from . import scenarios
from .errors import ConfigError, SeaArmError
from .outputs import can_create_in, check_out_folder, refuse_link

DEFAULT_RUNS = Path("runs")


def _progress_bar(description: str, enabled: bool):
    """``(update, close)`` of a progress bar on stderr that appears with the first update (a
    refusal before any work prints its one line alone)."""
    if not enabled:
        return None, lambda: None
    bar = None

    def update(fraction: float) -> None:
        nonlocal bar
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(
                total=100,
                desc=description,
                unit="%",
                file=sys.stderr,
                leave=False,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
            )
        bar.n = round(100 * fraction)
        bar.refresh()

    def close() -> None:
        if bar is not None:
            bar.close()

    return update, close


def _numbers(metrics: dict) -> list[str]:
    lines = []
    for key, value in metrics.items():
        if key == "pfl" and isinstance(value, dict):
            from .pfl.command import summary_line

            lines.append(summary_line(value))
            continue
        if key in ("scenario", "poses", "points", "wall_time_s") or isinstance(value, list):
            continue
        if isinstance(value, dict):
            inner = ", ".join(
                f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in value.items()
            )
            lines.append(f"  {key}: {inner}")
        elif isinstance(value, float):
            lines.append(f"  {key}: {value:.4g}")
        else:
            lines.append(f"  {key}: {value}")
    return lines


def _summary(metrics: dict, out: Path) -> list[str]:
    """The verdict, a short table by joint and what to open (every number is in metrics.json)."""
    import tomllib

    from .verdict import judge

    config = tomllib.loads((out / "config.toml").read_text())
    verdict = judge(metrics, config)
    if not verdict.checked:  # not a safety scenario (arm-hold, the rig): its own numbers
        return _numbers(metrics)
    lines = ["SAFE: every criterion met" if verdict.safe else
             "UNSAFE: " + "; ".join(verdict.failures)]  # fmt: skip
    if verdict.joints:
        lines.append(f"  {'joint':16s} {'servo load':>10s} {'deflection':>12s} {'switches':>8s}")
        for joint, row in verdict.joints.items():
            load = row.get("servo_load")
            peak, design = row.get("peak_spring_deflection_deg"), row.get("design_deflection_deg")
            deflection = f"{peak:.1f}/{design:g} deg" if peak is not None and design else "-"
            switches = row.get("switch_count", "-")
            lines.append(f"  {joint:16s} {'-' if load is None else f'{load:.2f}':>10s} "
                         f"{deflection:>12s} {switches!s:>8s}")  # fmt: skip
    iso = metrics.get("iso15066")
    if isinstance(iso, dict):
        region, limit = iso["body_region"], iso["quasi_static_limit_n"]
        lines.append(f"  contact force {iso['peak_force_n']:.1f} N (ISO/TS 15066 {region} limit "
                     f"{limit:.0f} N)")  # fmt: skip
    if isinstance(metrics.get("pfl"), dict):
        from .pfl.command import summary_line

        lines.append(summary_line(metrics["pfl"]))
    return lines


def cmd_list(_args) -> int:
    for scenario in scenarios.all_scenarios():
        print(f"{scenario.name:24s} [{scenario.robot}] {scenario.summary}")
    return 0


MAX_POSES = 100_000  # sea-arm check / validate: more is hours of work, not more evidence


def _out_arg(text: str) -> str:
    """An output path as argparse takes it: not empty, every name within the file system's
    255 bytes (refused as a usage error, before any work)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("an output path, not an empty string")
    for part in Path(text).parts:
        if len(os.fsencode(part)) > 255:
            raise argparse.ArgumentTypeError(
                f"names of at most 255 bytes ({part[:20]}... has {len(os.fsencode(part))})"
            )
    return text


def _inputs(config_file, config) -> list[str]:
    """The files a run reads: its --config and the springs' designs and curves."""
    from .config import input_files

    return ([str(config_file)] if config_file else []) + input_files(config)


def run_one(name: str, out: Path, config_file, sets, seed, quiet: bool, replay=True) -> dict:
    from .runner import build_config, run_scenario

    config = build_config(name, config_file, sets, seed)  # validates before any work
    check_out_folder(out, inputs=_inputs(config_file, config))
    update, close = _progress_bar(name, not quiet)
    try:
        metrics = run_scenario(name, config, out, update, replay=replay)
    finally:
        close()
    for warning in metrics.get("warnings", []):
        print(f"warning: {warning}", file=sys.stderr)
    if not quiet:
        print(
            f"ran {name} (seed {config.seed}, controller {config.controller.mode}) "
            f"in {metrics['wall_time_s']:.1f} s"
        )
        print("\n".join(_summary(metrics, out)))
        files = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
        print(f"results in {out}/: {', '.join(files)}")
        if (out / "report.html").exists():
            print(f"open {out / 'report.html'} (verdict, tables, figures, replay)")
    return metrics


def cmd_run(args) -> int:
    out = Path(args.out) if args.out else DEFAULT_RUNS / args.scenario
    _positive("--viz-speed", args.viz_speed, 100.0)
    hold_s = args.viz_hold_s
    if hold_s is not None:
        if args.viz is None:
            raise ConfigError("--viz-hold-s", hold_s, "only with --viz meshcat")
        if not (math.isfinite(hold_s) and hold_s >= 0):
            raise ConfigError(
                "--viz-hold-s", hold_s, "a finite number of seconds >= 0 (omit it: until Ctrl-C)"
            )
    if args.viz != "meshcat":
        _run(args, out)
        return 0
    from .runner import build_config
    from .viz.live import LiveWindow, ViewerError

    config = build_config(args.scenario, args.config, args.set or [], args.seed)  # no server
    check_out_folder(out, inputs=_inputs(args.config, config))  # for bad input
    try:
        live = LiveWindow(args.viz_host)
    except ViewerError as err:
        print(f"error: meshcat viewer failed: {err}", file=sys.stderr)
        return 3
    with live:  # the server ends with this block (and with this process, however it ends)
        print(f"meshcat viewer: {live.web_url}  (the run plays there once simulated)", flush=True)
        _run(args, out)
        return _live_view(out, live, args.viz_speed, hold_s)


def _run(args, out: Path) -> dict:
    return run_one(
        args.scenario,
        out,
        args.config,
        args.set or [],
        args.seed,
        args.quiet,
        replay=not args.no_replay,
    )


def _live_view(out: Path, live, speed: float, hold_s: float | None) -> int:
    """Play a finished run in the open viewer, then keep the page up for ``hold_s`` [s] (None:
    until Ctrl-C); a viewer failure keeps the results."""
    import time

    import numpy as np
    import tomllib

    from .description import load as load_description

    robot = tomllib.loads((out / "config.toml").read_text())["robot"]
    log = dict(np.load(out / "log.npz"))
    try:
        from .viz.live import play_live

        play_live(load_description(robot).model(), log, live, speed)
        until = "Ctrl-C" if hold_s is None else f"{hold_s:g} s (--viz-hold-s)"
        print(f"meshcat viewer: played; the page stays at {live.web_url} until {until}", flush=True)
        deadline = math.inf if hold_s is None else time.monotonic() + hold_s
        while time.monotonic() < deadline:
            if not live.running:
                raise RuntimeError(f"the meshcat server exited (status {live.process.poll()})")
            time.sleep(min(0.2, max(0.0, deadline - time.monotonic())))
    except KeyboardInterrupt:  # Ctrl-C ends the viewing, not an error
        return 0
    except Exception as err:  # server died, ...: the results are already written
        print(
            f"error: meshcat viewer failed: {err}; the run's results are in {out}/", file=sys.stderr
        )
        return 3
    return 0


def cmd_report(args) -> int:
    from .report import write_report

    path = write_report(args.runs, args.out)
    print(f"wrote {path}")
    return 0


def cmd_demo(args) -> int:
    """The main job with its defaults: every scenario, results under runs/demo/."""
    root = Path(args.out) if args.out else DEFAULT_RUNS / "demo"
    check_out_folder(root, replaced=False)  # one results folder per scenario in it
    for scenario in scenarios.all_scenarios():
        run_one(scenario.name, root / scenario.name, None, [], None, args.quiet)
    print(f"demo done: one folder per scenario in {root}/")
    return 0


def cmd_compare(args) -> int:
    from .compare import compare, format_table

    out = Path(args.out) if args.out else DEFAULT_RUNS / f"compare-{args.scenario}-{args.by}"
    update, close = _progress_bar(f"compare {args.scenario}", not args.quiet)
    try:
        table = compare(args.scenario, args.by, out, args.set or [], args.seed, update)
    finally:
        close()
    if not args.quiet:
        print(format_table(table))
    print(f"results in {out}/: compare.json, compare.csv and one folder per run")
    return 0


@contextlib.contextmanager
def _warning_lines():
    """sea-arm's warnings as ``warning: ...`` lines on stderr as they come."""
    import warnings

    from .errors import SeaArmWarning

    with warnings.catch_warnings():
        shown = warnings.showwarning
        said = set()

        def show(message, category, filename, lineno, file=None, line=None):
            if issubclass(category, SeaArmWarning):
                if str(message) not in said:  # once: every world of a run would say it again
                    said.add(str(message))
                    print(f"warning: {message}", file=sys.stderr)
            else:
                shown(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def _print_warnings(caught, skip=()) -> None:
    """sea-arm's warnings as ``warning: ...`` lines on stderr (one a warning)."""
    from .errors import SeaArmWarning

    for item in caught:
        if issubclass(item.category, SeaArmWarning) and not issubclass(item.category, skip):
            print(f"warning: {item.message}", file=sys.stderr)
        elif not issubclass(item.category, SeaArmWarning):
            import warnings

            warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)


def cmd_seaify(args) -> int:
    import warnings

    from .errors import SizingWarning
    from .seaify import DEFAULT_PRESET, seaify

    joints = {}
    for item in args.joint:
        name, _, preset = item.partition("=")
        if name in joints:
            raise ConfigError("--joint", item, f"each joint once ('{name}' is given twice)")
        joints[name] = preset or DEFAULT_PRESET
    caught: list = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            result = seaify(args.urdf, joints, args.out, args.presets, force=args.force,
                            package_dirs=args.package_path or ())  # fmt: skip
    finally:  # out of the recording block: a warning passed on is shown, not recorded again
        _print_warnings(caught, skip=(SizingWarning,))  # the check's lines follow
    for name, preset in result.items():
        print(
            f"{name}: {name}_motor -> {name}_hub -> {name}_spring "
            f"({preset.servo.model}, Ks {preset.spring.ks_nm_per_deg} N m/deg, damping "
            f"{preset.spring.damping_nm_s_per_rad} N m s/rad)"
        )
    for note in result.notes:
        print(f"note: {note}")
    for check in result.checks.values():
        print(f"check {check.line()}")
    out = Path(args.out)
    print(f"wrote {out} and {out.with_suffix('.sea.toml')}")
    return 0


def cmd_check(args) -> int:
    """The design check of a seaified URDF's SEAs: one line a joint; status 1 when one cannot
    hold its link."""
    from .config import read_sea_toml
    from .model import RobotModel
    from .seaify import check_urdf_file
    from .sizing import REFUSED, check_design

    urdf = Path(args.urdf)
    if not (1 <= args.poses <= MAX_POSES):
        raise ConfigError("--poses", args.poses, f"an integer in 1..{MAX_POSES}")
    if args.seed < 0:
        raise ConfigError("--seed", args.seed, "an integer >= 0")
    if urdf.is_dir():
        raise ConfigError("URDF", args.urdf, "a URDF file, not a folder")
    if not urdf.is_file():
        raise ConfigError("URDF", args.urdf, "an existing URDF file (no such file)")
    check_urdf_file(urdf)
    model = RobotModel(urdf)
    if not model.seas:
        raise ConfigError("URDF", args.urdf, "a URDF with SEAs (J_motor / J_spring): seaify it")
    sea_toml = Path(args.sea_toml) if args.sea_toml else urdf.with_suffix(".sea.toml")
    servos, springs = read_sea_toml(sea_toml, "SEA_TOML")
    missing = [s.name for s in model.seas if s.name not in servos or s.name not in springs]
    if missing:
        raise ConfigError("SEA_TOML", str(sea_toml),
                          f"servos and springs tables for {', '.join(missing)}")  # fmt: skip
    from .model_checks import model_problems

    for line in model_problems(urdf):
        print(f"warning: {line}")
    checks = check_design(model, servos, springs, other_poses=args.poses, seed=args.seed)
    for check in checks.values():
        print(check.line())
    return 1 if any(c.verdict == REFUSED for c in checks.values()) else 0


def cmd_campaign(args) -> int:
    from .campaign import run_campaign

    bar = None

    def progress(done: int, total: int) -> None:  # the bar appears once the work starts
        nonlocal bar
        if args.quiet:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, desc=f"campaign {args.scenario}", unit="run", file=sys.stderr)
        bar.n = done
        bar.refresh()

    try:
        with _warning_lines():
            summary = run_campaign(
                args.scenario,
                args.samples,
                args.seed,
                args.out,
                args.workers,
                args.backend,
                args.scheduler,
                args.vary or [],
                args.set or [],
                progress,
                {"ca_file": args.tls_ca_file, "cert": args.tls_cert, "key": args.tls_key},
                args.fidelity,
            )
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        print(
            f"interrupted: every finished row is kept in {args.out}/rows.jsonl; run the same "
            "command again to resume",
            file=sys.stderr,
        )
        return 130
    finally:
        if bar is not None:
            bar.close()
    rate = summary["runs_per_minute"]
    print(
        f"{summary['rows']} of {summary['samples']} samples done ({summary['computed_now']} now"
        + (f", {rate:.0f} runs/min" if rate else "")
        + f"); safe: {summary['safe']}, "
        f"errors: {summary['errors']}"
    )
    for criterion, value in summary["pass_rate"].items():
        print(f"  pass rate {criterion:45s} {value:.3f}" if value is not None else "")
    for joint, entry in summary.get("by_joint", {}).items():
        text = (f"  {joint:16s} servo load up to {entry['peak_servo_load']:.2f}, "
                f"{entry['overloads']} overloads")  # fmt: skip
        if "peak_deflection_deg" in entry:
            peak, design = entry["peak_deflection_deg"], entry["design_deflection_deg"]
            text += f"; deflection up to {peak:.1f}/{design:g} deg, {entry['past_design']} past it"
        print(text)
    failures = [c for c in summary["worst_cases"] if c["kind"] == "failure"]
    if failures:
        shown = failures[:10]
        print(f"  failing runs, {summary['failing']} (criterion, margin to its bound; first "
              f"{len(shown)}, all in summary.json):")  # fmt: skip
        for case in shown:
            print(f"    FAIL #{case['index']}: {'; '.join(case['failures'])} (margin "
                  f"{case['margin']:+.3f}); replay: {case['replay']}")  # fmt: skip
    print("  closest calls (share of each bound left):")
    for case in summary["worst_cases"]:
        if case["kind"] == "closest call":
            print(f"    #{case['index']}: {case['criterion']}, margin {case['margin']:+.3f}; "
                  f"replay: {case['replay']}")  # fmt: skip
    print(
        f"results in {shlex.quote(str(args.out))}/: rows.jsonl, summary.json, envelope.png, worst/"
    )
    return 0


def cmd_pfl(args) -> int:
    """ISO/TS 15066 power and force limiting of a social scenario (sea_arm.pfl.command)."""
    from .pfl import command

    out = Path(args.out) if args.out else DEFAULT_RUNS / f"pfl-{args.scenario}"
    plan = command.plan(args.scenario, args.set or [], args.seed, args.region, out,
                        args.run_scaled)  # fmt: skip
    update, close = _progress_bar(f"pfl {args.scenario}", not args.json)
    try:
        result = command.run(plan, update)
    finally:
        close()
    if args.run_scaled:
        update, close = _progress_bar(f"pfl {args.scenario}, slowed", not args.json)
        try:
            command.run_scaled(plan, result, update)
        finally:
            close()
    command.write(result, out)
    if args.json:
        from .runner import _jsonable

        print(json.dumps(_jsonable(result), indent=2))
    else:
        print(command.verdict(result)[1])
        print(command.format_table(result))
    return 0 if result["pass"] else 1


def _add_pfl_parser(sub) -> None:
    """``sea-arm pfl``'s options (one block, so that it merges beside other commands)."""
    from .pfl.body_model import REGION_NAMES

    pfl_names = [s.name for s in scenarios.all_scenarios() if s.pfl is not None]
    pfl = sub.add_parser(
        "pfl",
        help="ISO/TS 15066 power and force limiting of a social scenario: permissible vs actual "
        "speed by body region, SEA vs rigid effective mass",
    )
    pfl.add_argument("scenario", choices=pfl_names, metavar="SCENARIO",
                     help=f"one of {', '.join(pfl_names)}")  # fmt: skip
    pfl.add_argument("--region", choices=REGION_NAMES,
                     help="only this body region (default: all five)")  # fmt: skip
    pfl.add_argument("--out", type=_out_arg, help="results folder (default runs/pfl-SCENARIO)")
    pfl.add_argument("--json", action="store_true", help="print the result as JSON")
    pfl.add_argument("--run-scaled", action="store_true",
                     help="also run the gesture slowed to the speed scale that complies "
                     "(into OUT/scaled)")  # fmt: skip
    pfl.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override one key, e.g. controller.mode=rigid (repeatable)")  # fmt: skip
    pfl.add_argument("--seed", type=int, help="random seed (default 0)")
    pfl.set_defaults(func=cmd_pfl)


def _positive(key: str, value: float, high: float) -> None:
    """A finite CLI number in (0, high], or a one-line error."""
    if not (math.isfinite(value) and 0 < value <= high):
        raise ConfigError(key, value, f"a finite number in (0, {high:g}]")


def cmd_keys(args) -> int:
    from .keys import table
    from .runner import build_config

    rows = table(build_config(args.scenario, args.config, args.set or []))
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print(f"configuration keys of {args.scenario} (give any with --set KEY=VALUE or in a "
          "--config TOML file)")  # fmt: skip
    width = max(len(r["key"]) for r in rows)
    for r in rows:
        default = json.dumps(r["default"])
        print(f"{r['key']:{width}s}  {default:>22s}  {r['unit'] or '-':10s} {r['range']:22s} "
              f"{r['what']}" + (f" [{r['source']}]" if r["source"] else ""))  # fmt: skip
    return 0


def cmd_robot_init(args) -> int:
    from .robot_init import init_robot

    if args.seed < 0:
        raise ConfigError("--seed", args.seed, "an integer >= 0")
    out = Path(args.out)
    refuse_link(out, "--out")
    stages = []

    def progress(stage: str) -> None:
        if stage not in stages:
            stages.append(stage)
            print(f"robot init: {stage} ...", file=sys.stderr, flush=True)

    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = init_robot(args.urdf, args.hand, out, args.sea, tuple(args.palm_m),
                           args.height, args.seed, progress)  # fmt: skip
    for line in found["warnings"]:
        print(f"warning: {line}")
    unique = {str(item.message): item for item in caught}  # each gesture check says it again
    _print_warnings(list(unique.values()))
    print(f"wrote {out}: SEAs {', '.join(found['joints'])} move the gestures; handshake at "
          f"{found['handshake_target_m']} m, wave at {found['wave_center_m']} m, physics "
          f"{found['physics_rate_hz']:g} Hz")  # fmt: skip
    print(f"next: sea-arm run handshake-tug --set robot={shlex.quote(str(out))}")
    return 0


def cmd_robot_show(args) -> int:
    from .description import load

    d = load(args.robot)
    print(f"robot {d.name}: {d.urdf}")
    print(f"  SEAs: {', '.join(d.spring_tables) or 'none'}; servos: "
          + ", ".join(f"{n} ({m})" for n, m in d.servo_models.items()))  # fmt: skip
    if d.has_hand:
        print(f"  hand: {d.hand_link} at {list(d.palm_m)} m ({d.hand_frame}); forearm grip "
              f"{d.forearm_link} at {list(d.forearm_grip_m)} m")  # fmt: skip
        print(f"  gestures move: {', '.join(d.gesture_joints) or 'every servo joint'}")
        print(f"  handshake target {d.handshake_target_m} m; wave {d.wave_center_m} m")
    for key, source in d.sources.items():
        print(f"  [{key}] {source}")
    return 0


def cmd_bench(args) -> int:
    from .bench import run_benchmark

    _positive("--seconds", args.seconds, 600.0)
    if args.repeats < 1 or args.repeats > 1000:
        raise ConfigError("--repeats", args.repeats, "an integer in 1..1000")
    if not 2 <= args.campaign_samples <= 10000:
        raise ConfigError("--campaign-samples", args.campaign_samples, "an integer in 2..10000")
    if not 1 <= args.campaign_rounds <= 20:
        raise ConfigError("--campaign-rounds", args.campaign_rounds, "an integer in 1..20")

    def progress(text: str) -> None:
        print(f"bench: {text}...", file=sys.stderr, flush=True)

    results = run_benchmark(
        seconds=args.seconds,
        repeats=args.repeats,
        campaign_samples=args.campaign_samples,
        progress=progress,
        campaign_rounds=args.campaign_rounds,
    )
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        from .bench import format_targets

        print("\n".join(format_targets(results["targets"], results)))
        for key, value in results.items():
            if key == "targets":
                continue
            if key == "campaign_by_round":
                for k, one in enumerate(value, 1):
                    short = (
                        (name.removeprefix("campaign_").replace("runs_per_min_", ""), v)
                        for name, v in one.items()
                    )  # fmt: skip
                    print(f"{f'  round {k}':36s} " + ", ".join(f"{n} {v}" for n, v in short))
                continue
            if isinstance(value, dict):
                value = ", ".join(f"{k} {v}" for k, v in value.items())
            print(f"{key:36s} {value}")
    return 0


def cmd_validate(args) -> int:
    from .validation import run_validation

    if not (1 <= args.poses <= MAX_POSES):
        raise ConfigError("--poses", args.poses, f"an integer in 1..{MAX_POSES}")
    if args.seed < 0:
        raise ConfigError("--seed", args.seed, "an integer >= 0")
    if not 500.0 <= args.rate_hz <= 20000.0:
        raise ConfigError("--rate-hz", args.rate_hz, "within 500-20000 Hz")
    if args.robot:
        from .description import load as load_description

        load_description(args.robot).require_hand("validate --robot")
    results = run_validation(args.seed, args.poses, args.rate_hz, args.robot or "")
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        print(f"sea-arm (PyBullet, {args.rate_hz:g} Hz) vs MuJoCo (RK4, 0.1 ms), seed {args.seed}")
        for check in results["checks"]:
            verdict = "pass" if check["pass"] else "FAIL"
            print(f"  {verdict}  {check['value']:10.3g} <= {check['bound']:<8.3g} "
                  f"{check['unit']:4s} {check['name']}")  # fmt: skip
        print("all checks pass" if results["passed"] else "some checks FAIL")
    return 0 if results["passed"] else 1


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
    if "sweep_s" in record["design"]:
        d = record["design"]
        print(f"  swept {d['swept']} designs ({d['feasible']} feasible) in {d['sweep_s']:.0f} s")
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
    count = (high - low + 1) * (int(round((last - first) / step)) + 1)
    if count > 2000:
        raise ConfigError("--coil-mm", " ".join(f"{v:g}" for v in args.coil_mm),
                          f"at most 2000 designs per family ({count} asked)")  # fmt: skip


def cmd_spring_design(args) -> int:
    import math

    from .design.material import Material
    from .design.procedure import design
    from .design.sweep import DesignTarget, SweepConfig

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
    bar = None

    def progress(done: int, total: int) -> None:  # the bar appears once the sweep runs
        nonlocal bar
        if args.json:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(desc="spring sweep", unit="design", file=sys.stderr, leave=False)
        bar.total = total
        bar.n = done
        bar.refresh()

    try:
        record = design(target, Path(args.out), material, config, progress)
    finally:
        if bar is not None:
            bar.close()
    _print_design(record, args.out, args.json)
    return 0


def cmd_spring_analyse(args) -> int:
    from .design.procedure import analyse

    out = Path(args.out) if args.out else None
    if args.max_torque_nm is not None:
        _positive("--max-torque-nm", args.max_torque_nm, 200.0)
    record = analyse(Path(args.geometry), out, args.max_torque_nm)
    _print_design(record, out, args.json)
    return 0


def cmd_spring_convergence(args) -> int:
    from .design.procedure import convergence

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


def cmd_identify(args) -> int:
    """Fit the spring and the servo from a bench recording; write a --config TOML, a JSON, a
    figure."""
    from .identify.procedure import identify
    from .identify.recording import BenchFacts, read_recording
    from .identify.report import plain, to_json, write
    from .outputs import staged_folder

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


def _hw_options(args):
    from .hardware.session import HardwareOptions

    if args.protocol not in (1, 2):
        raise ConfigError("--protocol", args.protocol, "1 (MX firmware 1.0) or 2 (MX 2.0, X)")
    for key, value in (("--servo-id", args.servo_id), ("--zero-tick", args.zero_tick)):
        if not 0 <= value <= (252 if key == "--servo-id" else 4095):
            raise ConfigError(key, value, "0-252" if key == "--servo-id" else "0-4095")
    run_only = {}
    if hasattr(args, "no_watchdog"):  # hw run
        run_only = {"watchdog": not args.no_watchdog, "move_s": args.move_s,
                    "settle_s": args.settle_s}  # fmt: skip
    return HardwareOptions(port=args.port, baud=args.baud, protocol=args.protocol,
                           servo_id=args.servo_id, encoder=args.encoder,
                           encoder_counts_per_rev=args.encoder_counts, zero_tick=args.zero_tick,
                           **run_only)  # fmt: skip


def cmd_hw_run(args) -> int:
    """A bench scenario on the servos; the same results folder as a simulated run."""
    from .hardware.run import run_on_hardware
    from .hardware.session import HardwareLimitError
    from .runner import build_config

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
    return 0


def cmd_hw_check(args) -> int:
    """Bus, IDs, models, registers: read and compared, nothing written."""
    from .hardware.check import check_bench
    from .runner import build_config

    config = build_config(args.scenario, args.config, args.set or [], None)
    report = check_bench(config, _hw_options(args))
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for name, device in report.get("devices", {}).items():
            print(f"  {name}: {device}")
        for name, value in report.get("registers", {}).items():
            print(f"  {name} = {value}")
        for note in report["notes"]:
            print(f"  note: {note}")
        for problem in report["problems"]:
            print(f"  problem: {problem}")
        print("bench OK (nothing was written)" if report["ok"] else "bench NOT OK")
    return 0 if report["ok"] else 1


def cmd_hw_emulate(args) -> int:
    """The emulated bench on a pty, until Ctrl-C or SIGTERM."""
    import time

    from .hardware.emulator import Emulator
    from .runner import build_config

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


class _Parser(argparse.ArgumentParser):
    """argparse with sea-arm's one-line errors (the usage is one --help away)."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see {self.prog} --help)\n")


def _add_spring_parser(sub) -> None:
    spring = sub.add_parser("spring", help="design or analyse a TPU torsional spring (FEA)")
    spring_sub = spring.add_subparsers(dest="spring_command", required=True)
    des = spring_sub.add_parser(
        "design", help="the paper's design sweep (Table 3) for a target stiffness"
    )
    des.add_argument("--target-ks-nm-per-deg", type=float, required=True,
                     help="stiffness to reach [N m/deg] (paper: 0.064)")  # fmt: skip
    des.add_argument("--max-torque-nm", type=float, required=True,
                     help="torque at the design deflection [N m] (paper: 0.64)")  # fmt: skip
    des.add_argument("--od-mm", type=float, default=70.0, help="outer diameter (paper: 70)")
    des.add_argument("--id-mm", type=float, default=25.0, help="inner diameter (paper: 25)")
    des.add_argument(
        "--thickness-mm", type=float, help="fix the axial thickness (default: chosen, 3-20 mm)"
    )
    des.add_argument("--family", action="append", choices=["s-curve", "spiral"],
                     help="arm shapes to sweep (repeatable; default both)")  # fmt: skip
    des.add_argument("--spires", type=int, nargs=2, default=[6, 10], metavar=("MIN", "MAX"),
                     help="spire counts to sweep (Table 3: 6-10)")  # fmt: skip
    des.add_argument("--coil-mm", type=float, nargs=3, default=[2.0, 4.0, 0.4],
                     metavar=("MIN", "MAX", "STEP"), help="coil thickness (Table 3)")  # fmt: skip
    des.add_argument("--modulus-factor", type=float, default=1.0,
                     help="effective-modulus factor for infill/anisotropy")  # fmt: skip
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


def _add_identify_parser(sub) -> None:
    ide = sub.add_parser(
        "identify", help="fit Ks, damping, P gain and torque cap from a bench recording"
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


def build_parser() -> argparse.ArgumentParser:
    from importlib.metadata import PackageNotFoundError, version

    try:
        release = version("sea-arm")
    except PackageNotFoundError:  # a source tree, not installed
        release = "unknown"
    parser = _Parser(
        prog="sea-arm",
        description=__doc__.splitlines()[0],
        epilog="Results go to runs/ by default; `sea-arm keys SCENARIO` lists every key --set "
        "takes; each command's --help has the rest.",
    )
    parser.add_argument("--version", action="version", version=f"sea-arm {release}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    names = [s.name for s in scenarios.all_scenarios()]
    scenario_help = f"one of {', '.join(names)}"
    sub.add_parser("list", help="list the scenarios").set_defaults(func=cmd_list)

    keys = sub.add_parser(
        "keys", help="every configuration key of a scenario: unit, default, range, source"
    )
    keys.add_argument("scenario", nargs="?", default="handshake", choices=names,
                      metavar="SCENARIO", help=scenario_help + " (default: handshake)")  # fmt: skip
    keys.add_argument("--json", action="store_true", help="print the table as JSON")
    keys.add_argument("--config", help="TOML file laid over the defaults (its robot's joints)")
    keys.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="e.g. --set robot=my.robot.toml: the keys of that robot's joints",
    )
    keys.set_defaults(func=cmd_keys)

    robot = sub.add_parser("robot", help="robot descriptions: scaffold one from a seaified "
                           "URDF, or show one")  # fmt: skip
    robot_sub = robot.add_subparsers(dest="robot_command", metavar="COMMAND", required=True)
    init = robot_sub.add_parser(
        "init",
        help="scaffold ROBOT.toml from a seaified URDF: chain, handshake and wave poses, person, "
        "forearm grip, physics rate (about 10-60 s)",
    )
    init.add_argument("urdf", metavar="URDF", help="a URDF with SEAs (from seaify)")
    init.add_argument("--sea", metavar="SEA_TOML",
                      help="its springs and servos (default: URDF's .sea.toml)")  # fmt: skip
    init.add_argument("--hand", required=True, metavar="LINK", help="the link a person grips")
    init.add_argument(
        "--palm-m",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 0.0),
        metavar=("X", "Y", "Z"),
        help="the palm point in the hand link's frame [m] (default 0 0 0)",
    )
    init.add_argument("--height", type=float, metavar="M",
                      help="the handshake height [m] (default: inferred)")  # fmt: skip
    init.add_argument("--seed", type=int, default=0, help="seed of the sampled poses (default 0)")
    init.add_argument("--out", required=True, metavar="ROBOT.toml", help="the file to write")
    init.set_defaults(func=cmd_robot_init)
    show = robot_sub.add_parser("show", help="a robot description: its joints and defaults")
    show.add_argument("robot", metavar="ROBOT", help="arm, bench, rig or a robot.toml path")
    show.set_defaults(func=cmd_robot_show)

    run = sub.add_parser("run", help="run one scenario")
    run.add_argument("scenario", choices=names, metavar="SCENARIO", help=scenario_help)
    run.add_argument("--out", type=_out_arg, help="results folder (default runs/SCENARIO)")
    run.add_argument("--config", help="TOML file laid over the defaults")
    run.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override one key, e.g. --set controller.mode=rigid (repeatable)",
    )
    run.add_argument("--seed", type=int, help="random seed (default 0)")
    run.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    run.add_argument("--viz", choices=["meshcat"], help="play the run in a live meshcat viewer")
    run.add_argument(
        "--viz-host",
        default="127.0.0.1",
        help="address the viewer listens on (default 127.0.0.1: this machine only)",
    )
    run.add_argument("--viz-speed", type=float, default=1.0, help="playback speed factor")
    run.add_argument(
        "--viz-hold-s",
        type=float,
        metavar="SECONDS",
        help="keep the viewer up this long after the playback (default: until Ctrl-C)",
    )
    run.add_argument("--no-replay", action="store_true", help="do not write replay.html")
    run.set_defaults(func=cmd_run)

    rep = sub.add_parser("report", help="an HTML report of one run, or runs side by side")
    rep.add_argument("runs", nargs="+", help="run folders")
    rep.add_argument(
        "--out",
        type=_out_arg,
        help="output file (default DIR/report.html, or compare-report.html in the folder that "
        "holds the runs)",
    )
    rep.set_defaults(func=cmd_report)

    comp = sub.add_parser("compare", help="one scenario run several ways, metrics side by side")
    comp.add_argument("scenario", choices=names, metavar="SCENARIO", help=scenario_help)
    comp.add_argument(
        "--by",
        default="controller",
        choices=["controller", "joint"],
        help="controller: sea-hybrid, sea-pid, rigid; joint: the bench and each "
        "arm SEA joint in single-joint mode",
    )
    comp.add_argument(
        "--out", type=_out_arg, help="results folder (default runs/compare-SCENARIO-BY)"
    )
    comp.add_argument("--set", action="append", metavar="KEY=VALUE",
                      help="override one key in every run (repeatable)")  # fmt: skip
    comp.add_argument("--seed", type=int, help="random seed (default 0)")
    comp.add_argument("--quiet", action="store_true", help="no progress bar and no table")
    comp.set_defaults(func=cmd_compare)

    sea = sub.add_parser("seaify", help="turn revolute joints of a URDF into SEAs")
    sea.add_argument("urdf", help="input URDF")
    sea.add_argument(
        "--joint",
        action="append",
        required=True,
        metavar="NAME[=PRESET]",
        help="a revolute joint to turn into an SEA; presets: mx28-tpu (default, "
        "the paper's), mx64-eq1, mx106-eq1, mx106-full, xm430-eq1, xm540-eq1, xh540-eq1, "
        "ph54-100-eq1, ph54-200-eq1, or a table of --presets",
    )
    sea.add_argument("--presets", help="TOML file of presets (see sea_arm/seaify.py)")
    sea.add_argument("--out", type=_out_arg, required=True,
                     help="output URDF, in an existing folder (it is not created)")  # fmt: skip
    sea.add_argument("--force", action="store_true",
                     help="write the output although the design check finds a joint that cannot "
                     "hold its link")  # fmt: skip
    sea.add_argument("--package-path", action="append", metavar="DIR",
                     help="a folder to look for package:// meshes in, first (repeatable; then "
                     "the URDF's folder and its parents, then $ROS_PACKAGE_PATH)")  # fmt: skip
    sea.set_defaults(func=cmd_seaify)

    chk = sub.add_parser(
        "check",
        help="design check of a seaified URDF: gravity load vs servo cap, spring deflection vs "
        "its stop, static stability, one line per SEA (status 1 if one cannot hold)",
    )
    chk.add_argument("urdf", help="a URDF with SEAs (from seaify)")
    chk.add_argument("sea_toml", nargs="?", metavar="SEA_TOML",
                     help="its springs and servos (default: URDF's .sea.toml)")  # fmt: skip
    chk.add_argument("--poses", type=int, default=64,
                     help="random poses of the other joints per point of the joint's own range "
                     "(default 64)")  # fmt: skip
    chk.add_argument("--seed", type=int, default=0, help="seed of the poses (default 0)")
    chk.set_defaults(func=cmd_check)

    from .campaign import FIDELITIES

    camp = sub.add_parser("campaign", help="Monte-Carlo safety campaign, resumable")
    camp.add_argument("scenario", choices=["handshake"], help="handshake")
    camp.add_argument("--samples", type=int, required=True, help="people to draw (>= 1)")
    camp.add_argument("--seed", type=int, default=0, help="population seed (default 0)")
    camp.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    camp.add_argument("--backend", default="local", choices=["local", "dask"],
                      help="local process pool (default) or a Dask cluster")  # fmt: skip
    camp.add_argument(
        "--scheduler",
        help="Dask scheduler address: tls://HOST:PORT (with --tls-*) or tcp://HOST:PORT (plain: "
        "only on a network you trust, see the README)",
    )
    camp.add_argument(
        "--fidelity",
        default="exact",
        choices=list(FIDELITIES),
        help="exact: physics at 1 kHz (the reference); fast: 500 Hz, validated against exact "
        "(identical verdicts, peaks within 3 %%; README)",
    )
    camp.add_argument("--tls-ca-file", help="PEM: the CA that signed the cluster's certificates")
    camp.add_argument("--tls-cert", help="PEM: this client's certificate")
    camp.add_argument("--tls-key", help="PEM: this client's private key")
    camp.add_argument(
        "--vary",
        action="append",
        metavar="NAME",
        help="also vary: tau0_scale, ks_scale, damping_scale, controller_mode, and the hardware "
        "against the belief: plant_ks_scale, plant_damping_scale, plant_servo_torque_scale, "
        "plant_mass_scale, plant_payload_kg",
    )
    camp.add_argument("--set", action="append", metavar="KEY=VALUE",
                      help="override one key of the base configuration (repeatable)")  # fmt: skip
    camp.add_argument("--out", type=_out_arg, required=True,
                      help="campaign folder (the same command resumes it)")  # fmt: skip
    camp.add_argument("--quiet", action="store_true", help="no progress bar")
    camp.set_defaults(func=cmd_campaign)

    demo = sub.add_parser("demo", help="run every scenario with its defaults into runs/demo/")
    demo.add_argument("--out", type=_out_arg, help="results folder (default runs/demo)")
    demo.add_argument("--quiet", action="store_true", help="no progress bars and no summaries")
    demo.set_defaults(func=cmd_demo)

    val = sub.add_parser(
        "validate", help="check the simulated dynamics against MuJoCo (dev dependency)"
    )
    val.add_argument("--json", action="store_true", help="print the checks as JSON")
    val.add_argument("--seed", type=int, default=0, help="seed of the random poses")
    val.add_argument("--poses", type=int, default=20, help="random poses per check")
    val.add_argument(
        "--rate-hz", type=float, default=2000.0, help="PyBullet physics rate of the checks [Hz]"
    )
    val.add_argument("--robot", metavar="ROBOT",
                     help="a robot description (robot.toml) to check instead of the built-in "
                     "bench and arm")  # fmt: skip
    val.set_defaults(func=cmd_validate)

    bench = sub.add_parser("bench", help="inner-loop benchmark on the arm at 1 kHz")
    bench.add_argument("--json", action="store_true", help="print the figures as JSON")
    bench.add_argument("--seconds", type=float, default=2.0, help="simulated time per repeat [s]")
    bench.add_argument("--repeats", type=int, default=7, help="repeats; medians are quoted")
    bench.add_argument("--campaign-samples", type=int, default=96,
                       help="people per campaign throughput run (default 96)")  # fmt: skip
    bench.add_argument("--campaign-rounds", type=int, default=3,
                       help="interleaved rounds of the campaign runs; medians are quoted "
                            "(default 3)")  # fmt: skip
    bench.set_defaults(func=cmd_bench)
    _add_spring_parser(sub)
    _add_pfl_parser(sub)
    _add_identify_parser(sub)
    _add_hw_parser(sub, names)
    return parser


def _terminate(signum, frame):
    """SIGTERM stops sea-arm the way Ctrl-C does: workers stopped, finished results kept."""
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as done:  # --help, --version, or a usage error already printed
        return int(done.code or 0)
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    try:
        with _warning_lines():  # sea-arm's warnings as one line each, whatever the command
            return args.func(args)
    except SeaArmError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `sea-arm keys | head`: the reader left, nothing to say
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as err:  # a bug, not the user's input: one line, the details in a file
        import tempfile
        import traceback

        with tempfile.NamedTemporaryFile(
            "w", prefix="sea-arm-internal-error-", suffix=".log", delete=False
        ) as log:
            log.write(f"sea-arm {' '.join(sys.argv[1:])}\n")
            traceback.print_exc(file=log)
        print(
            f"internal error: {type(err).__name__}: {err} (details in {log.name}; please "
            "report it with that file at the project's issue tracker)",
            file=sys.stderr,
        )
        return 70


if __name__ == "__main__":
    sys.exit(main())
