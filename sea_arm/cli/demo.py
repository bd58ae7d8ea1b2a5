"""``sea-arm demo``: every scenario with its defaults."""

from __future__ import annotations

from pathlib import Path

from .. import scenarios
from ..io.outputs import check_out_folder
from .common import DEFAULT_RUNS, _out_arg
from .run import run_one


def cmd_demo(args) -> int:
    """The main job with its defaults: every scenario, results under runs/demo/."""
    root = Path(args.out) if args.out else DEFAULT_RUNS / "demo"
    check_out_folder(root, replaced=False)  # one results folder per scenario in it
    for scenario in scenarios.all_scenarios():
        run_one(scenario.name, root / scenario.name, None, [], None, args.quiet)
    print(f"demo done: one folder per scenario in {root}/")
    return 0


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
    demo = sub.add_parser("demo", help="run every scenario with its defaults into runs/demo/")
    demo.add_argument("--out", type=_out_arg, help="results folder (default runs/demo)")
    demo.add_argument("--quiet", action="store_true", help="no progress bars and no summaries")
    demo.set_defaults(func=cmd_demo)
