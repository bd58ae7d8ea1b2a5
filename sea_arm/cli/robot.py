"""``sea-arm robot init`` and ``sea-arm robot show``: robot descriptions."""

from __future__ import annotations

import shlex
import sys
from pathlib import Path

from ..errors import ConfigError
from ..io.outputs import refuse_link
from .common import _print_warnings


def cmd_robot_init(args) -> int:
    from ..runner.robot_init import init_robot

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
    from ..model.description import load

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


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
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
