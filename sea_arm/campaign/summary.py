"""A campaign's summary: the counts, each criterion's margins, the failing runs and the closest
calls with the command that replays each, and the envelope figure."""

from __future__ import annotations

import shlex
import statistics
from pathlib import Path

import numpy as np

from ..io.outputs import refuse_link, write_atomic
from ..world.population import RANGES, Person
from .samples import CRITERIA, VARIATIONS, Sample, is_criterion, sample_config


def summarise(rows: dict[int, dict], scenario, sets, out: Path, seed, samples) -> dict:
    """Pass rates per criterion, the worst cases (with the command that replays each), and
    the safety-envelope figure."""
    ordered = [rows[k] for k in sorted(rows)]
    finished = [r for r in ordered if r.get("error") is None]
    n = len(ordered)
    pass_rate = {}  # over every row: a run that raised passes no criterion
    for criterion in CRITERIA:
        failing = sum(any(is_criterion(criterion, f) for f in r["failures"]) for r in finished)
        pass_rate[criterion] = (len(finished) - failing) / n if n else None
    by_joint = {}  # the population's extremes per joint, named as the robot names them
    from ..runner.run import build_config

    base = build_config(scenario, sets=list(sets))  # the nominal caps and design deflections
    caps = {name: servo.max_torque_nm for name, servo in base.servos.items()}
    designs = {name: spring.design_deflection_deg for name, spring in base.springs.items()}
    worst_cases, failing_count = _worst_cases(finished, scenario, sets, out, designs)
    for row in finished:
        m = row["metrics"]
        for joint, torque in m["peak_servo_torque_nm"].items():
            entry = by_joint.setdefault(joint, {"peak_servo_load": 0.0, "overloads": 0})
            if caps.get(joint):
                entry["peak_servo_load"] = max(entry["peak_servo_load"], torque / caps[joint])
            entry["overloads"] += bool(m["servo_overload"].get(joint))
            at_cap = (m.get("servo_at_cap_s") or {}).get(joint, 0.0)
            entry["longest_at_cap_ms"] = max(entry.get("longest_at_cap_ms", 0.0), 1e3 * at_cap)
            entry["cap_touches"] = entry.get("cap_touches", 0) + bool(
                at_cap > 0 and not m["servo_overload"].get(joint)
            )
        for joint, deflection in m["peak_spring_deflection_deg"].items():
            entry = by_joint.setdefault(joint, {"peak_servo_load": 0.0, "overloads": 0})
            design = designs.get(joint)
            entry["peak_deflection_deg"] = max(entry.get("peak_deflection_deg", 0.0), deflection)
            entry["design_deflection_deg"] = design
            entry["past_design"] = entry.get("past_design", 0) + bool(
                design is not None and deflection > design
            )
    summary = {
        "scenario": scenario,
        "seed": seed,
        "samples": samples,
        "rows": n,
        "by_joint": by_joint,
        "errors": sum(1 for r in ordered if r.get("error") is not None),
        "safe": sum(1 for r in finished if r["ok"]),
        "pass_rate": pass_rate,
        "failing": failing_count,
        # every failing run first (up to LISTED_FAILURES, by criterion, then margin), then the
        # closest calls to each criterion's bound (CLOSEST_CALLS each); each with its replay
        "worst_cases": worst_cases,
    }
    effects = by_variation(finished)
    if effects:
        summary["by_variation"] = effects
    pfl = pfl_summary(finished)
    if pfl:
        summary["pfl"] = pfl
    if finished:
        _envelope_figure(finished, out / "envelope.png")
    return summary


VARIATION_BINS = 3


def by_variation(finished: list[dict]) -> dict:
    """Each numeric variation's effect on the safety criteria: the rows in thirds of its drawn
    range, with each third's safe share, servo overloads, largest spring deflection and peak
    contact force."""

    out = {}
    for name, spec in VARIATIONS.items():
        if isinstance(spec, list):
            continue
        rows = [r for r in finished if isinstance(r.get("params"), dict) and name in r["params"]]
        if not rows:
            continue
        low, high = spec
        bins = []
        for k in range(VARIATION_BINS):
            a = low + (high - low) * k / VARIATION_BINS
            b = low + (high - low) * (k + 1) / VARIATION_BINS
            chosen = [r for r in rows if a <= r["params"][name] < b
                      or (k == VARIATION_BINS - 1 and r["params"][name] == b)]  # fmt: skip
            metrics = [r["metrics"] for r in chosen]
            bins.append({
                "range": [a, b],
                "rows": len(chosen),
                "safe": sum(bool(r["ok"]) for r in chosen),
                "overloads": sum(any(m["servo_overload"].values()) for m in metrics),
                "peak_spring_deflection_deg": max(
                    (max(m["peak_spring_deflection_deg"].values(), default=0.0)
                     for m in metrics), default=None),
                "median_spring_deflection_deg": float(np.median(
                    [max(m["peak_spring_deflection_deg"].values(), default=0.0)
                     for m in metrics])) if metrics else None,
                "peak_contact_force_n": max((m["peak_contact_force_n"] for m in metrics),
                                            default=None),
            })  # fmt: skip
        out[name] = bins
    return out


LISTED_FAILURES = 50  # failing runs listed (and given a replay file) in a summary
CLOSEST_CALLS = 3  # passing runs listed per criterion, closest to its bound first


def margins(row: dict, designs: dict[str, float]) -> dict[str, float]:
    """A row's margin to each criterion's bound with a measure, as a share of the bound (1: far
    inside, 0: at it, < 0: past it): the servos' time at the cap against the overload rule's
    OVERLOAD_MIN_S (a row without it: its peak load), each spring's peak against its design
    deflection (``designs``, by SEA name), the peak contact force against the hand's ISO/TS 15066
    quasi-static limit."""
    from ..safety.metrics import ISO_QUASI_STATIC_N, OVERLOAD_MIN_S

    m = row["metrics"]
    out = {}
    at_cap = m.get("servo_at_cap_s")
    if at_cap:
        out["servo overload"] = 1.0 - max(at_cap.values()) / OVERLOAD_MIN_S
    else:
        overload = any(m["servo_overload"].values())
        out["servo overload"] = -1.0 if overload else 1.0 - row["peak_servo_load"]
    peaks = m["peak_spring_deflection_deg"]
    if peaks:
        shares = [peak / designs[name] for name, peak in peaks.items()]
        out["spring beyond its design deflection"] = 1.0 - max(shares)
    out["contact force over the ISO/TS 15066 limit"] = (
        1.0 - m["peak_contact_force_n"] / ISO_QUASI_STATIC_N["hand"]
    )
    regions = (m.get("pfl") or {}).get("by_region", {}).values()
    shares = [r["min_margin_m_s"] / r["permissible_speed_m_s"] for r in regions
              if r.get("min_margin_m_s") is not None
              and r.get("permissible_speed_m_s")]  # fmt: skip
    if shares:  # the margin to the permissible speed, as a share of it, at its tightest region
        out["power and force limiting"] = min(shares)
    return out


def pfl_summary(finished: list[dict]) -> dict | None:
    """Per judged body region of the rows' PFL tables: the pass rate, the smallest and the
    median margin to the permissible speed [m/s] and the sample of the smallest; the contact's
    pass rate and its largest pressure."""
    tables = [(r["index"], r["metrics"].get("pfl")) for r in finished]
    tables = [(k, t) for k, t in tables if isinstance(t, dict)]
    if not tables:
        return None
    out: dict = {"rows": len(tables), "by_region": {}}
    for region in tables[0][1]["regions_judged"]:
        found = [(k, t["by_region"].get(region, {})) for k, t in tables]
        margins_m_s = [(row["min_margin_m_s"], k) for k, row in found
                       if row.get("min_margin_m_s") is not None]  # fmt: skip
        entry = {"pass_rate": sum(bool(row.get("pass")) for _, row in found) / len(found)}
        if margins_m_s:
            smallest = min(margins_m_s)
            entry.update({
                "min_margin_m_s": smallest[0], "min_margin_sample": smallest[1],
                "median_margin_m_s": statistics.median(m for m, _ in margins_m_s),
            })  # fmt: skip
        out["by_region"][region] = entry
    contacts = [t["contact"] for _, t in tables if t.get("contact")]
    if contacts:
        areas = sorted({a for c in contacts for a in c.get("pass_by_area", {})})
        out["contact"] = {
            "pass_rate": sum(bool(c["pass"]) for c in contacts) / len(contacts),
            "pass_rate_by_area": {
                a: sum(bool(c.get("pass_by_area", {}).get(a)) for c in contacts) / len(contacts)
                for a in areas
            },
            "max_pressure_n_per_cm2": max(c.get("pressure_n_per_cm2") or 0.0 for c in contacts),
            "region": contacts[0]["region"],
        }
    return out


def _criterion_of(failure: str) -> str:
    for criterion in CRITERIA:
        if is_criterion(criterion, failure):
            return criterion
    return failure


def _worst_cases(finished: list[dict], scenario, sets, out: Path, designs) -> tuple[list, int]:
    """Every failing run first, by criterion (CRITERIA's order) and then margin (furthest past
    the bound first); then, per criterion with a measure, the CLOSEST_CALLS passing runs nearest
    its bound. Each entry: index, kind, criterion, margin, failures, peak load, replay."""
    order = {c: k for k, c in enumerate(CRITERIA)}
    failing, passing = [], []
    for row in finished:
        row_margins = margins(row, designs)
        if row["failures"]:
            criterion = min((_criterion_of(f) for f in row["failures"]),
                            key=lambda c: order.get(c, len(order)))  # fmt: skip
            failing.append((order.get(criterion, len(order)), row_margins.get(criterion, -1.0),
                            criterion, row, row_margins))  # fmt: skip
        else:
            passing.append((row, row_margins))
    failing.sort(key=lambda item: (item[0], item[1], item[3]["index"]))
    cases = []

    def case(kind, criterion, margin, row):
        cases.append({
            "index": row["index"], "kind": kind, "criterion": criterion,
            "margin": None if margin is None else round(float(margin), 4),
            "failures": row["failures"], "peak_servo_load": row["peak_servo_load"],
            "replay": _replay_command(scenario, sets, row, out),
        })  # fmt: skip

    for _, margin, criterion, row, _ in failing[:LISTED_FAILURES]:
        case("failure", criterion, margin, row)
    for criterion in CRITERIA:
        ranked = sorted((m[criterion], row["index"], row) for row, m in passing
                        if criterion in m)  # fmt: skip
        for margin, _, row in ranked[:CLOSEST_CALLS]:
            case("closest call", criterion, margin, row)
    return cases, len(failing)


def _replay_command(scenario, sets, row, out: Path) -> str:
    """Write the sample's configuration as a TOML file and return the command that replays it
    alone (with its replay.html)."""
    import tomli_w

    from ..runner.run import build_config

    p = row["params"]
    person = Person(row["index"], {k: p[k] for k in RANGES})
    sample = Sample(row["index"], person, {k: p[k] for k in VARIATIONS if k in p})
    config = sample_config(build_config(scenario, sets=list(sets)), sample)
    from ..config.build import to_dict

    stem = f"sample_{row['index']}"
    path = out / "worst" / f"{stem}.toml"
    refuse_link(path.parent, "--out")
    path.parent.mkdir(exist_ok=True)
    write_atomic(path, tomli_w.dumps(to_dict(config)))
    return shlex.join(
        ["sea-arm", "run", scenario, "--config", str(path), "--out", str(out / "worst" / stem)]
    )


def _envelope_figure(rows, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    modes = sorted({r["params"].get("controller_mode", "sea-hybrid") for r in rows})
    for mode in modes:
        chosen = [r for r in rows if r["params"].get("controller_mode", "sea-hybrid") == mode]
        tug = [r["params"]["tug_magnitude_n"] for r in chosen]
        ax1.scatter(tug, [r["peak_servo_load"] for r in chosen], s=12, label=mode)
        ax2.scatter(tug, [r["metrics"]["peak_contact_force_n"] for r in chosen], s=12, label=mode)
    failing = [r for r in rows if r["failures"]]
    touched = [r for r in rows if not r["failures"] and r["peak_servo_load"] >= 0.999]
    for ax, value in ((ax1, lambda r: r["peak_servo_load"]),
                      (ax2, lambda r: r["metrics"]["peak_contact_force_n"])):  # fmt: skip
        if touched:
            ax.scatter([r["params"]["tug_magnitude_n"] for r in touched],
                       [value(r) for r in touched], s=40, facecolors="none",
                       edgecolors="tab:orange", lw=1.0,
                       label=f"touched the cap < 20 ms ({len(touched)})")  # fmt: skip
        if failing:
            ax.scatter([r["params"]["tug_magnitude_n"] for r in failing],
                       [value(r) for r in failing], s=55, marker="x", color="tab:red", lw=1.6,
                       label=f"failing ({len(failing)}): listed first in summary.json")  # fmt: skip
    ax1.axhline(1.0, color="k", lw=0.8, ls="--", label="servo maximum torque")
    ax1.set_xlabel("tug force [N]")
    ax1.set_ylabel("peak servo torque / maximum [-]")
    ax2.set_xlabel("tug force [N]")
    ax2.set_ylabel("peak contact force [N]")
    ax2.set_title("ISO/TS 15066 hand limit: 140 N", fontsize=9)
    for ax in (ax1, ax2):
        ax.legend(fontsize=8)
    fig.suptitle(f"Safety envelope over {len(rows)} people")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
