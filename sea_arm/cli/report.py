"""``sea-arm report RUN...``: an HTML report of runs."""

from __future__ import annotations

from .common import _out_arg


def cmd_report(args) -> int:
    from pathlib import Path

    from ..errors import ConfigError
    from ..runner.report import is_campaign, write_campaign_report, write_report

    campaigns = [run for run in args.runs if is_campaign(Path(run))]
    if campaigns and len(args.runs) > 1:
        raise ConfigError("report", campaigns[0], "one campaign folder alone, or run folders")
    if campaigns:
        path = write_campaign_report(campaigns[0], args.out)
    else:
        path = write_report(args.runs, args.out)
    print(f"wrote {path}")
    return 0


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
    rep = sub.add_parser("report", help="an HTML report of one run, runs side by side, or a "
                         "campaign")  # fmt: skip
    rep.add_argument("runs", nargs="+", help="run folders, or one campaign folder")
    rep.add_argument(
        "--out",
        type=_out_arg,
        help="output file (default DIR/report.html, or compare-report.html in the folder that "
        "holds the runs)",
    )
    rep.set_defaults(func=cmd_report)
