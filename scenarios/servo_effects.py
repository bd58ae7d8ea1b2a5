"""How much each servo model beyond the ideal moves the bench results and the handshake's safety
figures, at realistic and at worst-case values: the table in docs/servo.md.

Each row runs bench-fixed (switches, recovery), bench-sine (Fig. 7 tracking RMS),
bench-sine-disturbed (Fig. 8 RMS against the modified reference) and a handshake campaign of
--samples people with hand tugs to 12 N (servo overloads, springs past the design deflection,
the largest deflection, the peak contact force), with the row's settings on top of the defaults
(the published gear-train friction). About 1 min a row on 2 cores at 200 people.

    python scenarios/servo_effects.py --samples 200 --out runs/servo-effects
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from sea_arm.campaign import run_campaign
from sea_arm.runner import build_config, run_scenario

ROWS = [
    ("ideal servo (no friction: the old default)", ["plant.published_friction=false"]),
    ("published friction (the default)", []),
    ("friction x2", ["plant.friction_scale=2"]),
    ("backlash 0.33 deg (MX datasheets)", ["plant.backlash_deg=0.33"]),
    ("backlash 1 deg (worn)", ["plant.backlash_deg=1.0"]),
    ("latency 2 ms (1 ms adapter timer, 1 Mbps)", ["plant.latency_ms=2"]),
    ("latency 16 ms (FTDI's default timer)", ["plant.latency_ms=16"]),
    ("supply sag 0.5 V at stall", ["plant.supply_drop_v=0.5"]),
    ("supply sag 2 V at stall", ["plant.supply_drop_v=2"]),
]
POPULATION = ["population.tug_magnitude_n=[0, 12]"]


def bench(sets: list[str], out: Path) -> dict:
    found = {}
    for scenario in ("bench-fixed", "bench-sine", "bench-sine-disturbed"):
        m = run_scenario(scenario, build_config(scenario, sets=sets), out / scenario,
                         replay=False, report=False)  # fmt: skip
        found[scenario] = m
    return {
        "switches": found["bench-fixed"]["switch_count"],
        "recovery_s": found["bench-fixed"]["recovery_time_s"],
        "fig7_rms_deg": found["bench-sine"]["tracking_rms_deg"],
        "fig8_rms_deg": found["bench-sine-disturbed"]["tracking_rms_deg"],
    }


def safety(sets: list[str], samples: int, out: Path) -> dict:
    summary = run_campaign("handshake", samples, 1, out, sets=[*POPULATION, *sets])
    joints = summary["by_joint"].values()
    return {
        "safe": summary["safe"],
        "rows": summary["rows"],
        "overloads": sum(j["overloads"] for j in joints),
        "past_design": sum(j.get("past_design", 0) for j in joints),
        "largest_deflection_deg": max(j.get("peak_deflection_deg", 0.0) for j in joints),
        "peak_contact_force_n": max(
            r["metrics"]["peak_contact_force_n"] for r in _rows(out)
        ),  # fmt: skip
    }


def _rows(out: Path):
    with open(out / "rows.jsonl") as f:
        for line in f:
            row = json.loads(line)
            if row.get("error") is None:
                yield row


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=200)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="servo-effects-"))
    results = []
    print("| servo | bench-fixed switches | recovery [s] | Fig. 7 RMS [deg] | Fig. 8 RMS [deg] | "
          f"handshake, {args.samples} people (tugs to 12 N): safe | overloads | past 10 deg | "
          "largest deflection [deg] | peak contact force [N] |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|")
    for k, (label, sets) in enumerate(ROWS):
        start = time.monotonic()
        b = bench(sets, out / f"row{k}")
        s = safety(sets, args.samples, out / f"row{k}" / "campaign")
        results.append({"row": label, "sets": sets, **b, **s,
                        "wall_s": time.monotonic() - start})  # fmt: skip
        print(f"| {label} | {b['switches']} | {b['recovery_s']:.2f} | {b['fig7_rms_deg']:.2f} | "
              f"{b['fig8_rms_deg']:.2f} | {s['safe']}/{s['rows']} | {s['overloads']} | "
              f"{s['past_design']} | {s['largest_deflection_deg']:.2f} | "
              f"{s['peak_contact_force_n']:.1f} |", flush=True)  # fmt: skip
    (out / "servo_effects.json").write_text(json.dumps(results, indent=1))
    print(f"results in {out}/servo_effects.json", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
