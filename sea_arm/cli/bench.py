"""``sea-arm bench``: the inner-loop benchmark."""

from __future__ import annotations

import json
import sys

from ..errors import ConfigError
from .common import _positive


def cmd_bench(args) -> int:
    from ..bench import run_benchmark

    _positive("--seconds", args.seconds, 600.0)
    if args.repeats < 1 or args.repeats > 1000:
        raise ConfigError("--repeats", args.repeats, "an integer in 1..1000")
    if not 2 <= args.campaign_samples <= 10000:
        raise ConfigError("--campaign-samples", args.campaign_samples, "an integer in 2..10000")
    if not 1 <= args.campaign_rounds <= 20:
        raise ConfigError("--campaign-rounds", args.campaign_rounds, "an integer in 1..20")

    def progress(text: str) -> None:
        print(f"bench: {text}...", file=sys.stderr, flush=True)

    results = run_benchmark(
        seconds=args.seconds,
        repeats=args.repeats,
        campaign_samples=args.campaign_samples,
        progress=progress,
        campaign_rounds=args.campaign_rounds,
    )
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        from ..bench import format_targets

        print("\n".join(format_targets(results["targets"], results)))
        for key, value in results.items():
            if key == "targets":
                continue
            if key == "campaign_by_round":
                for k, one in enumerate(value, 1):
                    short = (
                        (name.removeprefix("campaign_").replace("runs_per_min_", ""), v)
                        for name, v in one.items()
                    )  # fmt: skip
                    print(f"{f'  round {k}':36s} " + ", ".join(f"{n} {v}" for n, v in short))
                continue
            if isinstance(value, dict):
                value = ", ".join(f"{k} {v}" for k, v in value.items())
            print(f"{key:36s} {value}")
    return 0


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
    bench = sub.add_parser(
        "bench",
        help="inner-loop benchmark on the arm at 1 kHz (about 10 min)",
        description="The loop's and the campaigns' benchmarks (docs/benchmark.md). Takes about "
        "10 minutes on 2 cores with the defaults (three rounds of 96-person campaigns).",
    )
    bench.add_argument("--json", action="store_true", help="print the figures as JSON")
    bench.add_argument("--seconds", type=float, default=2.0, help="simulated time per repeat [s]")
    bench.add_argument("--repeats", type=int, default=7, help="repeats; medians are quoted")
    bench.add_argument("--campaign-samples", type=int, default=96,
                       help="people per campaign throughput run (default 96)")  # fmt: skip
    bench.add_argument("--campaign-rounds", type=int, default=3,
                       help="interleaved rounds of the campaign runs; medians are quoted "
                            "(default 3)")  # fmt: skip
    bench.set_defaults(func=cmd_bench)
