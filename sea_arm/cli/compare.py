"""``sea-arm compare SCENARIO``: one scenario run several ways."""

from __future__ import annotations

from pathlib import Path

from .common import DEFAULT_RUNS, _out_arg, _progress_bar


def cmd_compare(args) -> int:
    from ..runner.compare import all_safe, compare, format_table, summary_keys

    out = Path(args.out) if args.out else DEFAULT_RUNS / f"compare-{args.scenario}-{args.by}"
    update, close = _progress_bar(f"compare {args.scenario}", not args.quiet)
    try:
        table = compare(args.scenario, args.by, out, args.set or [], args.seed, update)
    finally:
        close()
    if not args.quiet:
        for label, row in table.items():
            if "verdict.safe" in row:
                print(f"{label}: " + ("SAFE" if row["verdict.safe"] else
                                      "UNSAFE: " + row["verdict.failures"]))  # fmt: skip
        print(format_table(table, None if args.all else summary_keys(table)))
        if not args.all:
            print("(the verdict and the key safety numbers; --all: every metric)")
    print(f"results in {out}/: compare.json, compare.csv and one folder per run")
    return 0 if all_safe(table) else 1


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
    comp = sub.add_parser("compare", help="one scenario run several ways, metrics side by side")
    comp.add_argument("scenario", choices=names, metavar="SCENARIO", help=scenario_help)
    comp.add_argument(
        "--all",
        action="store_true",
        help="the full table of every metric (default: the verdict and the key safety numbers)",
    )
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
