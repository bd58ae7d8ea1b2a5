"""``sea-arm seaify`` and ``sea-arm check``: SEA-ify a URDF, and its design check."""

from __future__ import annotations

from pathlib import Path

from ..errors import ConfigError
from .common import MAX_POSES, _out_arg, _print_warnings


def cmd_seaify(args) -> int:
    import warnings

    from ..errors import SizingWarning
    from ..robot.seaify import DEFAULT_PRESET, seaify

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
    from ..config.build import read_sea_toml
    from ..model.dynamics import RobotModel
    from ..robot.seaify import check_urdf_file
    from ..robot.sizing import REFUSED, check_design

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
    from ..model.checks import model_problems

    for line in model_problems(urdf):
        print(f"warning: {line}")
    checks = check_design(model, servos, springs, other_poses=args.poses, seed=args.seed)
    for check in checks.values():
        print(check.line())
    return 1 if any(c.verdict == REFUSED for c in checks.values()) else 0


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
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
    sea.add_argument("--presets", help="TOML file of presets (see sea_arm/robot/seaify.py)")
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
