"""``sea-arm validate``: the dynamics against MuJoCo."""

from __future__ import annotations

import json

from ..errors import ConfigError
from .common import MAX_POSES


def cmd_validate(args) -> int:
    from ..validation import run_validation

    if not (1 <= args.poses <= MAX_POSES):
        raise ConfigError("--poses", args.poses, f"an integer in 1..{MAX_POSES}")
    if args.seed < 0:
        raise ConfigError("--seed", args.seed, "an integer >= 0")
    if not 500.0 <= args.rate_hz <= 20000.0:
        raise ConfigError("--rate-hz", args.rate_hz, "within 500-20000 Hz")
    if args.robot:
        from ..model.description import load as load_description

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


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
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
