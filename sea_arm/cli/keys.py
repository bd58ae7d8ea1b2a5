"""``sea-arm list`` and ``sea-arm keys SCENARIO``: the scenarios and their configuration keys."""

from __future__ import annotations

import json

from .. import scenarios


def cmd_list(_args) -> int:
    for scenario in scenarios.all_scenarios():
        print(f"{scenario.name:24s} [{scenario.robot}] {scenario.summary}")
    return 0


def cmd_keys(args) -> int:
    from ..config.keys import table
    from ..runner.run import build_config

    if args.scenario is None:  # which scenario's keys? say what there is
        print("sea-arm keys SCENARIO: the configuration keys of one scenario; the scenarios:")
        cmd_list(args)
        return 0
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


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
    sub.add_parser("list", help="list the scenarios").set_defaults(func=cmd_list)

    keys = sub.add_parser(
        "keys", help="every configuration key of a scenario: unit, default, range, source"
    )
    keys.add_argument("scenario", nargs="?", default=None, choices=names,
                      metavar="SCENARIO",
                      help=scenario_help + " (none: the list of them)")  # fmt: skip
    keys.add_argument("--json", action="store_true", help="print the table as JSON")
    keys.add_argument("--config", help="TOML file laid over the defaults (its robot's joints)")
    keys.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="e.g. --set robot=my.robot.toml: the keys of that robot's joints",
    )
    keys.set_defaults(func=cmd_keys)
