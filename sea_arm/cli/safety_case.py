"""``sea-arm safety-case ROBOT --out DIR``: an ISO 13482-style safety case
(:mod:`sea_arm.safetycase.case`)."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import _out_arg


def cmd_safety_case(args) -> int:
    from ..safetycase import case as command

    plan = command.plan(args.robot, args.scenarios, args.samples, Path(args.out),
                        args.recording, args.set or [])  # fmt: skip
    say = (lambda text: None) if args.quiet else (lambda text: print(text, file=sys.stderr))
    case = command.run(plan, say)
    for hazard in case["hazards"]:
        print(f"  {hazard['id']} {hazard['verdict']:9s} {hazard['hazard']}")
    print(
        f"safety case: {case['verdict']}; results in {plan.out}/: safety_case.html, "
        "safety_case.pdf, safety_case.json, runs/"
    )
    return 0 if case["verdict"] == "PASS" else 1


def add_parser(sub, names: list[str]) -> None:
    from ..safetycase.case import CAMPAIGN_SAMPLES, SCENARIOS

    case = sub.add_parser(
        "safety-case",
        help="an ISO 13482-style safety case of a robot: hazards, limits, evidence, verdicts "
        "(HTML, PDF, JSON; a few minutes)",
        description="Runs the social scenarios, the elbow fold three ways, a handshake campaign "
        "and the MuJoCo validation, then writes one document per robot. Takes a few minutes "
        "(the campaign most of it). Exit 0: every hazard PASS; 1: one FAIL or NOT SHOWN.",
    )
    case.add_argument("robot", help="arm, or the path of a robot description (robot.toml)")
    case.add_argument(
        "--scenarios",
        nargs="+",
        metavar="NAME",
        help=f"the social scenarios to run (default: {' '.join(SCENARIOS)})",
    )
    case.add_argument(
        "--samples",
        type=int,
        default=CAMPAIGN_SAMPLES,
        help=f"people in the handshake campaign (default {CAMPAIGN_SAMPLES}; 0: none)",
    )
    case.add_argument(
        "--recording",
        metavar="PATH",
        help="a bench recording to identify (its intervals go in the evidence)",
    )
    case.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="a configuration key for every run (repeatable)",
    )
    case.add_argument("--out", type=_out_arg, required=True, help="the case's folder")
    case.add_argument("--quiet", action="store_true", help="no progress lines")
    case.set_defaults(func=cmd_safety_case)
