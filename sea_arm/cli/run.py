"""``sea-arm run SCENARIO``: one scenario, its results folder, the live viewer."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..errors import ConfigError
from ..io.outputs import check_out_folder
from .common import DEFAULT_RUNS, _inputs, _out_arg, _positive, _progress_bar, command_seconds


def _numbers(metrics: dict) -> list[str]:
    lines = []
    for key, value in metrics.items():
        if key == "pfl" and isinstance(value, dict):
            from ..runner.pfl import summary_line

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

    from ..safety.verdict import judge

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
            at_cap = (metrics.get("servo_at_cap_s") or {}).get(joint)
            note = ""
            if at_cap and not row.get("servo_overload"):  # a touch, not an overload
                note = f"  at the cap {at_cap * 1000:.0f} ms (an overload is 20 ms or more)"
            lines.append(f"  {joint:16s} {'-' if load is None else f'{load:.2f}':>10s} "
                         f"{deflection:>12s} {switches!s:>8s}{note}")  # fmt: skip
    iso = metrics.get("iso15066")
    if isinstance(iso, dict):
        region, limit = iso["body_region"], iso["quasi_static_limit_n"]
        lines.append(f"  contact force {iso['peak_force_n']:.1f} N (ISO/TS 15066 {region} limit "
                     f"{limit:.0f} N)")  # fmt: skip
    if isinstance(metrics.get("pfl"), dict):
        from ..runner.pfl import summary_line

        lines.append(summary_line(metrics["pfl"]))
    return lines


def run_one(name: str, out: Path, config_file, sets, seed, quiet: bool, replay=True) -> dict:
    from ..runner.run import build_config, run_scenario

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
            f"ran {name} (seed {config.seed}, controller {config.controller.mode}) in "
            f"{command_seconds():.1f} s (the simulation {metrics['wall_time_s']:.1f} s; "
            "the rest start-up, figures and the replay)"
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
        return _status(_run(args, out), out)
    from ..runner.run import build_config
    from ..viz.live import LiveWindow, ViewerError

    config = build_config(args.scenario, args.config, args.set or [], args.seed)  # no server
    check_out_folder(out, inputs=_inputs(args.config, config))  # for bad input
    try:
        live = LiveWindow(args.viz_host)
    except ViewerError as err:
        print(f"error: meshcat viewer failed: {err}", file=sys.stderr)
        return 3
    with live:  # the server ends with this block (and with this process, however it ends)
        print(f"meshcat viewer: {live.web_url}  (the run plays there once simulated)", flush=True)
        status = _status(_run(args, out), out)
        return _live_view(out, live, args.viz_speed, hold_s) or status


def _status(metrics: dict, out: Path) -> int:
    """The exit status of a finished run: 1 when its verdict is UNSAFE, else 0."""
    import tomllib

    from ..safety.verdict import judge

    verdict = judge(metrics, tomllib.loads((out / "config.toml").read_text()))
    return 1 if verdict.checked and not verdict.safe else 0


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

    from ..model.description import load as load_description

    robot = tomllib.loads((out / "config.toml").read_text())["robot"]
    log = dict(np.load(out / "log.npz"))
    try:
        from ..viz.live import play_live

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


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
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
