"""``sea-arm pfl SCENARIO``: ISO/TS 15066 power and force limiting."""

from __future__ import annotations

import json
from pathlib import Path

from .. import scenarios
from .common import DEFAULT_RUNS, _out_arg, _progress_bar


def cmd_pfl(args) -> int:
    """ISO/TS 15066 power and force limiting of a social scenario (sea_arm.runner.pfl)."""
    from ..runner import pfl as command

    out = Path(args.out) if args.out else DEFAULT_RUNS / f"pfl-{args.scenario}"
    plan = command.plan(args.scenario, args.set or [], args.seed, args.region, out,
                        args.run_scaled, args.config)  # fmt: skip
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
        from ..runner.run import _jsonable

        print(json.dumps(_jsonable(result), indent=2))
    else:
        print(command.verdict(result)[1])
        print(command.format_table(result))
    return 0 if result["pass"] else 1


def _add_pfl_parser(sub) -> None:
    """``sea-arm pfl``'s options (one block, so that it merges beside other commands)."""
    from ..safety.pfl.body_model import REGION_NAMES

    pfl_names = [s.name for s in scenarios.all_scenarios() if s.pfl is not None]
    pfl = sub.add_parser(
        "pfl",
        help="ISO/TS 15066 power and force limiting of a social scenario: permissible vs actual "
        "speed by body region, SEA vs rigid effective mass",
    )
    pfl.add_argument("scenario", choices=pfl_names, metavar="SCENARIO",
                     help=f"one of {', '.join(pfl_names)}")  # fmt: skip
    pfl.add_argument("--region", choices=REGION_NAMES,
                     help="only this body region (default: all twelve)")  # fmt: skip
    pfl.add_argument("--config", help="TOML file laid over the defaults")
    pfl.add_argument("--out", type=_out_arg, help="results folder (default runs/pfl-SCENARIO)")
    pfl.add_argument("--json", action="store_true", help="print the result as JSON")
    pfl.add_argument("--run-scaled", action="store_true",
                     help="also run the gesture slowed to the speed scale that complies "
                     "(into OUT/scaled)")  # fmt: skip
    pfl.add_argument("--set", action="append", metavar="KEY=VALUE",
                     help="override one key, e.g. controller.mode=rigid (repeatable)")  # fmt: skip
    pfl.add_argument("--seed", type=int, help="random seed (default 0)")
    pfl.set_defaults(func=cmd_pfl)


def add_parser(sub, names: list[str]) -> None:
    _add_pfl_parser(sub)
