"""``sea-arm campaign``: Monte-Carlo safety campaigns."""

from __future__ import annotations

import shlex
import sys

from .common import _out_arg, _warning_lines


def cmd_campaign(args) -> int:
    from ..campaign.run import run_campaign

    bar = None

    def progress(done: int, total: int) -> None:  # the bar appears once the work starts
        nonlocal bar
        if args.quiet:
            return
        if bar is None:
            from tqdm import tqdm

            bar = tqdm(total=total, desc=f"campaign {args.scenario}", unit="run", file=sys.stderr)
        bar.n = done
        bar.refresh()

    try:
        with _warning_lines():
            summary = run_campaign(
                args.scenario,
                args.samples,
                args.seed,
                args.out,
                args.workers,
                args.backend,
                args.scheduler,
                args.vary or [],
                args.set or [],
                progress,
                {"ca_file": args.tls_ca_file, "cert": args.tls_cert, "key": args.tls_key},
                args.fidelity,
                not args.no_pfl,
            )
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
            bar = None
        print(
            f"interrupted: every finished row is kept in {args.out}/rows.jsonl; run the same "
            "command again to resume",
            file=sys.stderr,
        )
        return 130
    finally:
        if bar is not None:
            bar.close()
    rate = summary["runs_per_minute"]
    print(
        f"{summary['rows']} of {summary['samples']} samples done ({summary['computed_now']} now"
        + (f", {rate:.0f} runs/min" if rate else "")
        + f"); safe: {summary['safe']}, "
        f"errors: {summary['errors']}"
    )
    for criterion, value in summary["pass_rate"].items():
        print(f"  pass rate {criterion:45s} {value:.3f}" if value is not None else "")
    for joint, entry in summary.get("by_joint", {}).items():
        text = (f"  {joint:16s} servo load up to {entry['peak_servo_load']:.2f}, "
                f"{entry['overloads']} overloads")  # fmt: skip
        if entry.get("cap_touches"):
            text += (f" ({entry['cap_touches']} touched the cap, the longest for "
                     f"{entry['longest_at_cap_ms']:.0f} ms: an overload is 20 ms or "
                     "more)")  # fmt: skip
        if "peak_deflection_deg" in entry:
            peak, design = entry["peak_deflection_deg"], entry["design_deflection_deg"]
            text += f"; deflection up to {peak:.1f}/{design:g} deg, {entry['past_design']} past it"
        print(text)
    pfl = summary.get("pfl")
    if pfl:
        for region, entry in pfl["by_region"].items():
            text = f"  PFL {region:12s} pass rate {entry['pass_rate']:.3f}"
            if "min_margin_m_s" in entry:
                text += (f", margin to the permissible speed {entry['min_margin_m_s']:+.3f} m/s "
                         f"at its smallest (#{entry['min_margin_sample']}), median "
                         f"{entry['median_margin_m_s']:+.3f}")  # fmt: skip
            print(text)
        if "contact" in pfl:
            c = pfl["contact"]
            print(f"  PFL contact ({c['region']}) pass rate {c['pass_rate']:.3f}, pressure up to "
                  f"{c['max_pressure_n_per_cm2']:.1f} N/cm2")  # fmt: skip
    for name, bins in summary.get("by_variation", {}).items():
        print(f"  by {name} (thirds of its range): safe, overloads, largest deflection (its "
              "median), peak contact force")  # fmt: skip
        for b in bins:
            if not b["rows"]:
                continue
            print(f"    {b['range'][0]:7.3g} - {b['range'][1]:<7.3g} "
                  f"{b['safe']:4d}/{b['rows']:<4d} "
                  f"{b['overloads']:3d} overloads  {b['peak_spring_deflection_deg']:5.1f} deg "
                  f"({b['median_spring_deflection_deg']:.1f})  "
                  f"{b['peak_contact_force_n']:5.1f} N")  # fmt: skip
    failures = [c for c in summary["worst_cases"] if c["kind"] == "failure"]
    if failures:
        shown = failures[:10]
        print(f"  failing runs, {summary['failing']} (criterion, margin to its bound; first "
              f"{len(shown)}, all in summary.json):")  # fmt: skip
        for case in shown:
            print(f"    FAIL #{case['index']}: {'; '.join(case['failures'])} (margin "
                  f"{case['margin']:+.3f}); replay: {case['replay']}")  # fmt: skip
    print("  closest calls (share of each bound left):")
    for case in summary["worst_cases"]:
        if case["kind"] == "closest call":
            print(f"    #{case['index']}: {case['criterion']}, margin {case['margin']:+.3f}; "
                  f"replay: {case['replay']}")  # fmt: skip
    print(
        f"results in {shlex.quote(str(args.out))}/: rows.jsonl, summary.json, envelope.png, worst/"
    )
    # 0: every sample safe; 1: some sample failed or raised (the campaign itself is done)
    return 0 if summary["safe"] == summary["rows"] and not summary["errors"] else 1


def add_parser(sub, names: list[str]) -> None:
    scenario_help = f"one of {', '.join(names)}"  # noqa: F841
    from ..campaign.run import FIDELITIES

    camp = sub.add_parser(
        "campaign",
        help="Monte-Carlo safety campaign, resumable",
        description="A Monte-Carlo safety campaign of handshakes, resumable. About 0.12 s a "
        "person on a core at the fast fidelity, 0.3 s at the exact one (2000 people on 2 cores: "
        "about 2 min fast, 5 min exact).",
    )
    camp.add_argument("scenario", choices=["handshake"], help="handshake")
    camp.add_argument("--samples", type=int, required=True, help="people to draw (>= 1)")
    camp.add_argument("--seed", type=int, default=0, help="population seed (default 0)")
    camp.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    camp.add_argument("--backend", default="local", choices=["local", "dask"],
                      help="local process pool (default) or a Dask cluster")  # fmt: skip
    camp.add_argument(
        "--scheduler",
        help="Dask scheduler address: tls://HOST:PORT (with --tls-*) or tcp://HOST:PORT (plain: "
        "only on a network you trust, see the README)",
    )
    camp.add_argument(
        "--fidelity",
        default="exact",
        choices=list(FIDELITIES),
        help="exact: physics at 1 kHz (the reference); fast: 500 Hz, validated against exact "
        "(identical verdicts, peaks within 3 %%; README)",
    )
    camp.add_argument("--tls-ca-file", help="PEM: the CA that signed the cluster's certificates")
    camp.add_argument("--tls-cert", help="PEM: this client's certificate")
    camp.add_argument("--tls-key", help="PEM: this client's private key")
    camp.add_argument(
        "--vary",
        action="append",
        metavar="NAME",
        help="also vary: tau0_scale, ks_scale, damping_scale, controller_mode, the servos beyond "
        "the ideal: friction_scale, backlash_deg, latency_ms, supply_drop_v, and the hardware "
        "against the belief: plant_ks_scale, plant_damping_scale, plant_servo_torque_scale, "
        "plant_mass_scale, plant_payload_kg",
    )
    camp.add_argument("--set", action="append", metavar="KEY=VALUE",
                      help="override one key of the base configuration (repeatable)")  # fmt: skip
    camp.add_argument("--out", type=_out_arg, required=True,
                      help="campaign folder (the same command resumes it)")  # fmt: skip
    camp.add_argument("--quiet", action="store_true", help="no progress bar")
    camp.add_argument(
        "--no-pfl",
        action="store_true",
        help="rows without their power-and-force-limiting table (about 5 %% faster)",
    )
    camp.set_defaults(func=cmd_campaign)
