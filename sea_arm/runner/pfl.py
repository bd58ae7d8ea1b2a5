"""``sea-arm pfl SCENARIO``: run a social scenario, then table its power-and-force-limiting
results by body region (minimum speed margin, limiting instant and link, SEA vs rigid effective
mass), point at ``pfl.png``, and give the speed scale that would make a too-fast gesture comply;
``--run-scaled`` runs the gesture at that scale and tables it again.

The run itself is a normal scenario run (``metrics.json`` with its ``pfl`` table, ``pfl.png``,
``safety.png``, ``report.html``; no replay) in ``--out``; the slowed run goes to ``OUT/scaled``.
``pfl.json`` holds what is printed.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError
from ..safety.pfl.body_model import REGION_NAMES, REGIONS
from ..safety.pfl.effective_mass import LIMITS

LIMIT_SHORT = {"sea": "SEA", "locked": "locked", "rigid_sim": "rigid-sim"}


def pfl_scenarios() -> list[str]:
    """The scenarios with a PFL analysis (the social ones)."""
    from .. import scenarios

    return [s.name for s in scenarios.all_scenarios() if s.pfl is not None]


@dataclass(frozen=True)
class PflPlan:
    """A validated ``sea-arm pfl`` request."""

    scenario: str
    config: object
    sets: tuple[str, ...]
    seed: int | None
    regions: tuple[str, ...]
    out: Path
    config_file: str | None = None


def plan(
    scenario: str,
    sets,
    seed: int | None,
    region: str | None,
    out: Path,
    run_scaled: bool,
    config_file: str | None = None,
) -> PflPlan:
    """Validate everything before any work (one :class:`ConfigError` for bad input)."""
    from .. import scenarios
    from ..io.outputs import check_out_folder
    from .run import build_config

    spec = scenarios.get(scenario).pfl
    if spec is None:
        raise ConfigError("scenario", scenario, f"one of {', '.join(pfl_scenarios())}")
    if region is not None and region not in REGIONS:
        raise ConfigError("--region", region, f"one of {', '.join(REGION_NAMES)}")
    if run_scaled and spec.speed_scaled is None:
        raise ConfigError("--run-scaled", scenario, "a scenario with a time scale")
    config = build_config(scenario, config_file, list(sets), seed)
    check_out_folder(out)
    regions = (region,) if region else REGION_NAMES
    return PflPlan(scenario, config, tuple(sets), seed, regions, out, config_file)


def _result(plan: PflPlan, metrics: dict, out: Path) -> dict:
    pfl = metrics["pfl"]
    rows = {name: pfl["by_region"][name] for name in plan.regions}
    scales = [row["speed_scale"] for row in rows.values() if row.get("speed_scale")]
    result = {
        "scenario": plan.scenario,
        "controller": plan.config.controller.mode,
        "as_run": pfl["as_run"],
        "regions_judged": pfl["regions_judged"],
        # every declared region's pass, whatever --region shows: the verdict's
        "judged_pass": {
            name: bool(pfl["by_region"][name].get("pass")) for name in pfl["regions_judged"]
        },
        "surfaces": pfl.get("surfaces", {}),
        "impact_pressure": pfl.get("impact_pressure", {}),
        "regions": rows,
        "speed_scale": min(scales) if scales else None,
        "effective_mass_kg": pfl["effective_mass_kg"],
        "contact": pfl["contact"],
        "out": str(out),
        "figure": str(out / "pfl.png"),
    }
    result["pass"] = verdict(result)[0]
    return result


def run(plan: PflPlan, progress=None) -> dict:
    """The scenario's run into ``plan.out`` and its PFL result."""
    from .run import run_scenario

    metrics = run_scenario(plan.scenario, plan.config, plan.out, progress, replay=False)
    return _result(plan, metrics, plan.out)


def run_scaled(plan: PflPlan, result: dict, progress=None) -> dict:
    """Run the gesture at ``result["speed_scale"]`` into ``OUT/scaled`` and add its result as
    ``result["scaled"]`` (or why nothing was run)."""
    from .. import scenarios
    from .run import build_config, run_scenario

    scale = result["speed_scale"]
    if scale is None:
        failing = [n for n, row in result["regions"].items() if not row.get("pass")]
        reason = (
            "only the zero-contact rule fails (" + ", ".join(failing) + "), and no speed fixes it"
            if failing
            else "every region shown is within its permissible speed: nothing to slow"
        )
        result["scaled"] = {"ran": False, "reason": reason}
        return result
    spec = scenarios.get(plan.scenario).pfl
    keys = spec.speed_scaled(plan.config.scenario, scale)
    sets = [*plan.sets, *(f"scenario.{key}={value!r}" for key, value in keys.items())]
    try:
        config = build_config(plan.scenario, plan.config_file, sets, plan.seed)
    except ConfigError as err:
        raise ConfigError(
            "--run-scaled", round(scale, 4), f"a slowdown the scenario's keys allow ({err})"
        ) from None
    out = plan.out / "scaled"
    metrics = run_scenario(plan.scenario, config, out, progress, replay=False)
    scaled = _result(
        PflPlan(plan.scenario, config, tuple(sets), plan.seed, plan.regions, out, plan.config_file),
        metrics,
        out,
    )
    scaled.update({"ran": True, "applied_speed_scale": scale, "keys": keys})
    result["scaled"] = scaled
    return result


def write(result: dict, out: Path) -> Path:
    """``pfl.json`` in ``out`` (infinite masses as null)."""
    from ..io.outputs import write_atomic
    from .run import _jsonable

    path = out / "pfl.json"
    write_atomic(path, json.dumps(_jsonable(result), indent=2) + "\n")
    return path


def _num(value, fmt: str, none: str = "-") -> str:
    if value is None:
        return none
    if value == float("inf"):
        return "inf"
    return format(value, fmt)


def format_table(result: dict) -> str:
    """The result as the lines ``sea-arm pfl`` prints."""
    lines = [
        f"sea-arm pfl {result['scenario']} (controller {result['controller']}; arm as run: "
        f"{LIMIT_SHORT[result['as_run']]}). Speeds at the outer points of every link, a person "
        "standing still, contact head-on along the motion.",
        f"{'region':10s} {'min margin':>11s} {'at [s]':>7s} {'link':21s} {'speed':>6s} "
        f"{'permitted':>9s}  {'m_eff SEA / locked / rigid-sim [kg]':35s} {'scale':>6s}  verdict",
    ]
    for name, row in result["regions"].items():
        judged = " (judged)" if name in result["regions_judged"] else ""
        masses = row.get("effective_mass_kg", {})
        mass_text = " / ".join(_num(masses.get(lim), ".3f") for lim in LIMITS)
        if row.get("pass"):
            verdict = "pass"
        elif not row.get("transient_contact_allowed", True):
            verdict = "FAIL: no transient contact allowed (ISO/TS 15066); keep clear of it"
        else:
            verdict = "FAIL: too fast"
        lines.append(
            f"{name:10s} {_num(row.get('min_margin_m_s'), '+.3f'):>7s} m/s "
            f"{_num(row.get('time_s'), '.2f'):>7s} {row.get('link', '-'):21s} "
            f"{_num(row.get('speed_m_s'), '.3f'):>6s} "
            f"{_num(row.get('permissible_speed_m_s'), '.3f'):>9s}"
            f"  {mass_text:35s} {_num(row.get('speed_scale'), '.3f'):>6s}  {verdict}{judged}"
        )
    lines.append(
        "(margin = permissible - actual speed [m/s] at the instant that uses the largest "
        "share of its permissible speed; permitted and scale for the arm as run)"
    )
    for region, checks in result.get("impact_pressure", {}).items():
        if not checks:
            continue
        worst = max(checks, key=lambda c: c["pressure_n_per_cm2"] / c["pressure_limit_n_per_cm2"])
        lines.append(
            f"pressure, {region}: a head-on impact at the gesture's speed on the "
            f"{worst['area'].replace('_', ' ')} from the {worst['surface']}: "
            f"{worst['pressure_n_per_cm2']:.0f} N/cm2 vs {worst['pressure_limit_n_per_cm2']:.0f} "
            f"({worst['force_n']:.0f} N over {worst['contact_area_cm2']:.2g} cm2): "
            + ("pass" if all(c["pass"] for c in checks) else "FAIL")
        )
    for name, limits in result["effective_mass_kg"].items():
        text = ", ".join(
            f"{LIMIT_SHORT[lim]} {limits[lim]['median']:.3f} ({limits[lim]['max']:.3f})"
            for lim in LIMITS
        )
        lines.append(f"effective mass along the motion at the {name}, median (max) [kg]: {text}")
    contact = result.get("contact")
    if contact:
        pressure_limit = contact["pressure_limit_n_per_cm2"]
        lines.append(
            f"contact ({contact['region']}, {contact['kind']}): peak {contact['peak_force_n']:.1f} "
            f"N (limit {contact['force_limit_n']:.0f}), energy {contact['energy_j']:.3g} J (limit "
            f"{contact['energy_limit_j']:.3g}), pressure "
            f"{_num(contact['pressure_n_per_cm2'], '.1f', '-')} N/cm2 on the "
            f"{contact.get('pressure_area') or '-'} from the {contact.get('surface') or '-'} "
            f"(limit {_num(pressure_limit, '.0f', 'not tabulated')}): "
            + ("pass" if contact["pass"] else "FAIL")
        )
    if result["speed_scale"] is not None:
        lines.append(
            f"to comply: run the gesture at {result['speed_scale']:.3f}x its speed "
            "(--run-scaled does)"
        )
    scaled = result.get("scaled")
    if scaled is not None and not scaled.get("ran"):
        lines.append(f"--run-scaled: nothing run: {scaled['reason']}")
    elif scaled is not None:
        lines.append(
            f"--run-scaled at {scaled['applied_speed_scale']:.3f}x "
            f"({', '.join(f'{k}={v:.4g}' for k, v in scaled['keys'].items())}):"
        )
        lines.extend("  " + line for line in format_table(scaled).splitlines()[1:])
    lines.append(f"figure: {result['figure']}; results in {result['out']}/")
    return "\n".join(lines)


def verdict(result: dict) -> tuple[bool, str]:
    """Whether the gesture as configured passes (every region the scenario declares, shown or
    not, and the contact if the run has one: the run's ``pfl`` criterion) and the line that says
    so (``sea-arm pfl`` prints it first, exit 1 if not)."""
    judged = list(result["judged_pass"])
    failing = [n for n in judged if not result["judged_pass"][n]]
    contact = result.get("contact")
    if contact and not contact["pass"]:
        failing.append(f"the {contact['region']} contact")
    others = [n for n in result["regions"] if n not in judged]
    aside = f"; shown, not judged for {result['scenario']}: {', '.join(others)}" if others else ""
    if failing:
        return False, f"pfl {result['scenario']}: FAIL ({', '.join(failing)}){aside}"
    if not judged and not contact:
        return True, f"pfl {result['scenario']}: nothing judged{aside}"
    passed = ", ".join(judged + ([f"the {contact['region']} contact"] if contact else []))
    return True, f"pfl {result['scenario']}: pass ({passed}){aside}"


def summary_line(pfl: dict) -> str:
    """One line of a run's ``pfl`` table for ``sea-arm run``'s summary."""
    parts = []
    for name in pfl["regions_judged"]:
        row = pfl["by_region"][name]
        parts.append(f"{name} {_num(row.get('min_margin_m_s'), '+.2f')} m/s")
    scale = pfl.get("speed_scale")
    return (
        f"  pfl: min speed margin {', '.join(parts)}"
        + (f"; comply at {scale:.2f}x speed" if scale else "")
        + " (sea-arm pfl for more)"
    )
