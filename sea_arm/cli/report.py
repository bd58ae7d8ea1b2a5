"""``sea-arm report RUN...``: an HTML report of runs."""

from __future__ import annotations

from .common import _out_arg


def cmd_report(args) -> int:
    from ..runner.report import write_report

    path = write_report(args.runs, args.out)
    print(f"wrote {path}")
    return 0


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
    rep = sub.add_parser("report", help="an HTML report of one run, or runs side by side")
    rep.add_argument("runs", nargs="+", help="run folders")
    rep.add_argument(
        "--out",
        type=_out_arg,
        help="output file (default DIR/report.html, or compare-report.html in the folder that "
        "holds the runs)",
    )
    rep.set_defaults(func=cmd_report)
