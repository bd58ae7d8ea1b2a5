"""``sea-arm safety-case ROBOT --out DIR``: one document, structured as an ISO 13482-style
safety case of a social robot that touches people, its numbers generated, never typed in.

It runs, into ``DIR/runs/``: the social scenarios (each with its ISO/TS 15066 PFL table), the
elbow fold three ways (the hybrid controller, a person's hand near the axis, and a controller
that never yields: a servo driven to its cap), a handshake campaign (every row with its PFL), and
``sea-arm validate``'s checks where MuJoCo is installed; with ``--recording`` it identifies that
bench recording too. Then it writes ``safety_case.json`` (every number), ``safety_case.html``
(rendered from that JSON only; each figure and table names the command that made it) and
``safety_case.pdf`` (Chromium's print to PDF; a well-kept tool rather than a PDF writer of our
own).

The hazards (ISO 13482's list for a robot arm that touches people, narrowed to what these models
can show), each with its limit, its evidence and a verdict: PASS, FAIL, or NOT SHOWN where no
evidence here can settle it (never a silent pass).
"""

from __future__ import annotations

import base64
import html
import json
import math
import shlex
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..errors import ConfigError, SeaArmError

SCENARIOS = ("handshake", "handshake-tug", "wave", "wave-bump", "wave-hold")
HAND_LEVER_M = 0.02  # a person's hand caught this near the closing joint's axis [m]
CAMPAIGN_SAMPLES = 50
CHROMIUM = ("chromium", "chromium-browser", "google-chrome")


@dataclass(frozen=True)
class Plan:
    robot: str  # "arm" or a robot.toml path
    scenarios: tuple[str, ...]
    samples: int
    out: Path
    recording: Path | None
    sets: tuple[str, ...]


def plan(robot: str, scenarios: list[str] | None, samples: int, out: Path,
         recording: str | None, sets: list[str]) -> Plan:  # fmt: skip
    """A validated request: refused before any work starts."""
    from .. import scenarios as registry
    from ..model.description import is_description_path
    from ..model.description import load as load_description

    if robot != "arm" and not is_description_path(robot):
        raise ConfigError("ROBOT", robot, "arm, or the path of a robot description (robot.toml)")
    if robot != "arm":
        load_description(robot).require_hand("safety-case")
    chosen = tuple(scenarios) if scenarios else SCENARIOS
    for name in chosen:
        if name not in SCENARIOS:
            raise ConfigError("--scenarios", name, f"some of {', '.join(SCENARIOS)}")
        registry.get(name)
    if not 0 <= samples <= 10000:
        raise ConfigError("--samples", samples, "an integer in 0..10000 (0: no campaign)")
    path = None
    if recording is not None:
        path = Path(recording)
        if not path.exists():
            raise ConfigError("--recording", recording, "a bench recording (a run folder or CSV)")
    return Plan(robot, chosen, samples, Path(out), path, tuple(sets))


def _robot_sets(plan: Plan) -> list[str]:
    return ([] if plan.robot == "arm" else [f"robot={plan.robot}"]) + list(plan.sets)


def _command(*words: str) -> str:
    return " ".join(shlex.quote(w) for w in ("sea-arm", *words))


def _run(name: str, sets: list[str], out: Path) -> dict:
    """One scenario run into ``out``: its metrics, its verdict and the command that makes it."""
    import tomllib

    from ..runner.run import build_config, run_scenario
    from ..safety.verdict import judge

    metrics = run_scenario(name, build_config(name, sets=sets), out, replay=False, report=False)
    config = tomllib.loads((out / "config.toml").read_text())
    verdict = judge(metrics, config)
    words = ["run", name, *[w for s in sets for w in ("--set", s)], "--out", str(out)]
    return {"metrics": metrics, "safe": verdict.safe, "failures": verdict.failures,
            "command": _command(*words), "out": str(out)}  # fmt: skip


def _robot_facts(plan: Plan, sets: list[str]) -> dict:
    from ..runner.run import build_config
    from ..world.simulation import Simulation

    config = build_config("elbow-fold", sets=sets)
    with Simulation(config) as sim:
        description = sim.description
        seas = []
        for sea in sim.model.seas:
            servo = sim.robot.servos[sea.name]
            spring = config.springs[sea.name]
            seas.append({
                "name": sea.name, "servo": config.servos[sea.name].model,
                "cap_nm": servo.max_torque_nm, "ks_nm_per_deg": spring.ks_nm_per_deg,
                "tau0_nm": spring.tau0_nm, "design_deflection_deg": spring.design_deflection_deg,
            })  # fmt: skip
        rigid = [n for n in sim.robot.servo_names if n not in sim.model.seas_by_name]
        return {
            "name": description.name,
            "description": str(description.path) if description.path else "built-in",
            "urdf": str(description.urdf),
            "seas": seas,
            "rigid_servos": rigid,
            "controller": config.controller.mode,
            "edge_radius_mm": (description.edge_radius_m or 1e-3) * 1e3,
        }


def _validation(robot: str) -> dict:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return {"run": False, "why": "MuJoCo is a development dependency (pip install -e '.[dev]')"}
    from ..validation import run_validation

    described = "" if robot == "arm" else robot
    result = run_validation(0, 3, 2000.0, described)
    result["run"] = True
    result["command"] = _command("validate", "--poses", "3",
                                 *(["--robot", described] if described else []))  # fmt: skip
    return result


def _identification(recording: Path, out: Path) -> dict:
    from ..identify.procedure import identify
    from ..identify.recording import read_recording

    ident = identify(read_recording(recording))
    found = {}
    for name, value in (("Ks", ident.stiffness.ks if ident.stiffness else None),
                        ("coulomb", getattr(ident.gear, "coulomb", None)),
                        ("viscous", getattr(ident.gear, "viscous", None)),
                        ("backlash", getattr(ident.gear, "backlash", None)),
                        ("latency", getattr(ident.gear, "latency", None))):  # fmt: skip
        if value is not None:
            found[name] = {"value": value.value, "low": value.low, "high": value.high,
                           "unit": value.unit}  # fmt: skip
    return {"recording": str(recording), "intervals": found, "missing": ident.missing,
            "command": _command("identify", str(recording))}  # fmt: skip


def _power_loss(sets: list[str], handshake: dict) -> dict:
    """Loss of power at the handshake's grip: each unpowered servo back-driven through its gear
    train holds only its Coulomb friction; where the arm's weight at that pose is more, it falls.
    The fall itself is not simulated here: a falling arm is NOT SHOWN, never a pass."""
    import numpy as np

    from ..runner.run import build_config
    from ..safety.pfl.gesture import joint_series
    from ..world.simulation import Simulation

    config = build_config("handshake", sets=sets)
    log = dict(np.load(Path(handshake["out"]) / "log.npz"))
    with Simulation(config) as sim:
        q, _ = joint_series(log, sim.model)
        grip = handshake["metrics"]["gesture_marks_s"]["grip"]
        k = int(np.searchsorted(log["time_s"], grip))
        gravity = sim.model.gravity(q[min(k, len(q) - 1)])
        joints = {}
        for name, servo in sim.robot.servos.items():
            joint = sim.model.servo_joints[name]
            load = abs(float(gravity[sim.model.v_index[joint]]))
            joints[name] = {"gravity_nm": load, "holding_friction_nm": servo.coulomb_nm,
                            "holds": bool(load <= servo.coulomb_nm)}  # fmt: skip
    return {"pose": "the handshake's grip", "joints": joints,
            "holds": all(j["holds"] for j in joints.values())}  # fmt: skip


def _hazards(evidence: dict) -> list[dict]:
    """The hazard list with its limits, evidence and verdicts (from the evidence only)."""
    scen, clamp, campaign = evidence["scenarios"], evidence["clamping"], evidence["campaign"]
    out = []
    # 1. impact at a gesture's speed
    judged = []
    for name, run in scen.items():
        pfl = run["metrics"].get("pfl") or {}
        for region in pfl.get("regions_judged", []):
            row = pfl["by_region"][region]
            judged.append((name, region, row.get("min_margin_m_s"), bool(row.get("pass"))))
    impacts_ok = bool(judged) and all(p for *_, p in judged)
    if campaign:
        impacts_ok = impacts_ok and campaign["pass_rate"].get("power and force limiting", 1.0) == 1
    worst = min((j for j in judged if j[2] is not None), key=lambda j: j[2], default=None)
    out.append({
        "id": "H1", "hazard": "impact at a gesture's speed",
        "limit": "ISO/TS 15066 Annex A: the permissible transient speed v = F/sqrt(mu K) per body "
                 "region, F the transient force limit or the force at which the robot's sharpest "
                 "surface reaches the transient pressure limit of one of the region's areas",
        "evidence": [f"{n}: {r.replace('_', ' ')} margin {m:+.2f} m/s" for n, r, m, _ in judged
                     if m is not None]
        + ([f"campaign of {campaign['rows']}: PFL pass rate "
            f"{campaign['pass_rate'].get('power and force limiting', float('nan')):.3f}"]
           if campaign else []),
        "worst": None if worst is None else f"{worst[0]}, {worst[1]}: {worst[2]:+.3f} m/s",
        "verdict": "PASS" if impacts_ok else "FAIL",
    })  # fmt: skip
    # 2. quasi-static clamping and pinching
    fold = clamp["elbow_fold"]["metrics"]["clamp"]
    press = clamp["palm_press"]["metrics"]["clamp"]
    out.append({
        "id": "H2", "hazard": "quasi-static clamping and pinching (a forearm in the elbow's fold; "
                              "a hand pressed by the palm on a table)",
        "limit": f"ISO/TS 15066 quasi-static: {fold['quasi_static_limit_n']:.0f} N "
                 f"({fold['region'].replace('_', ' ')}), {press['quasi_static_limit_n']:.0f} N "
                 f"({press['region']}), their areas' pressure limits",
        "evidence": [f"{fold['joint']} closing at {fold['lever_m'] * 100:.0f} cm: peak "
                     f"{fold['peak_force_n']:.1f} N, held {fold['held_force_n']:.1f} N "
                     f"(closed forms: cap {fold['closed_form_force_n']['servo_cap']:.1f} N, "
                     f"threshold {fold['closed_form_force_n']['threshold'] or math.nan:.1f} N)",
                     f"the palm pressing a hand ({press['lever_m'] * 100:.0f} cm from the "
                     f"{press['joint']}'s axis): peak {press['peak_force_n']:.1f} N, held "
                     f"{press['held_force_n']:.1f} N"],
        "verdict": "PASS" if fold["pass"] and press["pass"] else "FAIL",
    })  # fmt: skip
    hand = clamp["hand_in_elbow"]["metrics"]["clamp"]
    out.append({
        "id": "H3", "hazard": "a person's hand in a closing elbow",
        "limit": f"ISO/TS 15066 quasi-static: {hand['quasi_static_limit_n']:.0f} N (hand), "
                 "its areas' pressure limits",
        "evidence": [f"a hand {hand['lever_m'] * 100:.0f} cm from the {hand['joint']}'s axis: "
                     f"peak {hand['peak_force_n']:.1f} N, held {hand['held_force_n']:.1f} N, "
                     f"{hand['time_above_limit_s']:.2f} s above the limit"],
        "verdict": "PASS" if hand["pass"] else "FAIL",
    })  # fmt: skip
    fault = clamp["fault_at_cap"]["metrics"]["clamp"]
    out.append({
        "id": "H4", "hazard": "a fault that drives a servo to its cap (a controller that never "
                              "yields, closing on a forearm)",
        "limit": f"ISO/TS 15066 quasi-static: {fault['quasi_static_limit_n']:.0f} N",
        "evidence": [f"{fault['joint']} at its cap ({fault['servo_cap_nm']:.2f} N m) through its "
                     f"spring: held {fault['held_force_n']:.1f} N at {fault['lever_m'] * 100:.0f} "
                     f"cm (closed form {fault['closed_form_force_n']['servo_cap']:.1f} N)"],
        "verdict": "PASS" if fault["pass"] else "FAIL",
    })  # fmt: skip
    loss = evidence["power_loss"]
    falling = [n for n, j in loss["joints"].items() if not j["holds"]]
    out.append({
        "id": "H5", "hazard": "loss of power",
        "limit": "the arm stays where it is (each back-driven gear train's friction holds the "
                 "arm's weight), or its fall is shown harmless",
        "evidence": [f"{n}: weight {j['gravity_nm']:.3f} N m vs friction "
                     f"{j['holding_friction_nm']:.3f} N m" for n, j in loss["joints"].items()],
        "verdict": "PASS" if loss["holds"] else "NOT SHOWN",
        "note": None if loss["holds"] else
        f"{', '.join(falling)} cannot hold the arm unpowered; the fall is not simulated",
    })  # fmt: skip
    return out


ASSUMPTIONS = (
    "Nothing in this document is a certification. It is evidence from simulation, to be weighed "
    "by a safety engineer against ISO 13482 and measured on the hardware (ISO/TR 23482-1/-2).",
    "The body model and limits are ISO/TS 15066:2016 Annex A (Tables A.2, A.3); its pain-onset "
    "limits come from one study of adults, none of children.",
    "Modelling choices: which body regions each gesture can meet (the robot description's "
    "[regions]); the tissue as a half-space whose 1 cm^2 flat punch has the region's K; a line "
    "contact capped at the width of the area it crosses; edges filleted to the description's "
    "edge radius (1 mm unless given); the clamped body part resting against the link before the "
    "joint; the tissue's contact damping (zeta 0.3).",
    "The person stands still and is hit head-on along the arm's motion; the person's own "
    "motion during a touch is judged by the contact's force, energy and pressure, not its speed.",
    "The servo model: a PID on a torque-speed line with its cap, the published gear-train "
    "friction, backlash, bus latency, supply sag and heat as configured; its limits are in "
    "docs/servo.md. Identification intervals (where a recording is given) bound what was measured.",
    "Loss of power is judged statically (the unpowered gear trains' Coulomb friction against the "
    "arm's weight at the grip); a fall is not simulated.",
)


def run(plan: Plan, say=print) -> dict:
    """Everything into ``plan.out`` (a staged folder: the old case goes only when the new one is
    whole); returns the case's JSON."""
    from ..campaign.run import run_campaign
    from ..io.outputs import staged_folder

    sets = _robot_sets(plan)
    with staged_folder(plan.out) as stage:
        runs = stage / "runs"
        evidence: dict = {"scenarios": {}, "clamping": {}}
        for name in plan.scenarios:
            say(f"safety-case: {name}")
            evidence["scenarios"][name] = _run(name, sets, runs / name)
        say("safety-case: the elbow fold, four ways")
        folds = {
            "elbow_fold": [],
            "hand_in_elbow": ["scenario.region=hand", f"scenario.lever_m={HAND_LEVER_M}",
                              "scenario.overdrive_deg=45"],
            "fault_at_cap": ["controller.mode=sea-pid"],
            "palm_press": ["scenario.contact=palm", "scenario.region=hand"],
        }  # fmt: skip
        for key, extra in folds.items():
            evidence["clamping"][key] = _run("elbow-fold", sets + extra, runs / key)
        campaign = None
        if plan.samples:
            say(f"safety-case: a campaign of {plan.samples} handshakes")
            folder = runs / "campaign"
            summary = run_campaign("handshake", plan.samples, 0, folder, sets=sets)
            campaign = {
                "rows": summary["rows"], "safe": summary["safe"],
                "pass_rate": summary["pass_rate"], "pfl": summary.get("pfl"),
                "command": _command("campaign", "handshake", "--samples", str(plan.samples),
                                    *[w for s in sets for w in ("--set", s)], "--out",
                                    str(plan.out / "runs" / "campaign")),
            }  # fmt: skip
        evidence["campaign"] = campaign
        if "handshake" not in evidence["scenarios"]:
            evidence["scenarios_extra"] = {"handshake": _run("handshake", sets, runs / "handshake")}
        handshake = (evidence["scenarios"].get("handshake")
                     or evidence["scenarios_extra"]["handshake"])  # fmt: skip
        evidence["power_loss"] = _power_loss(sets, handshake)
        say("safety-case: validation against MuJoCo")
        evidence["validation"] = _validation(plan.robot)
        evidence["identification"] = (
            _identification(plan.recording, stage) if plan.recording else None
        )
        case = {
            "title": "safety case",
            "command": _command("safety-case", plan.robot, "--out", str(plan.out),
                                *(["--scenarios", *plan.scenarios] if plan.scenarios != SCENARIOS
                                  else []),
                                "--samples", str(plan.samples)),  # fmt: skip
            "robot": _robot_facts(plan, sets),
            "standards": "ISO 13482:2014 (personal care robots: hazards, requirements), ISO/TR "
                         "23482-1/-2 (tests, application), ISO/TS 15066:2016 Annex A (limits)",
            "hazards": _hazards(evidence),
            "evidence": _strip(evidence, plan.out, stage),
            "assumptions": list(ASSUMPTIONS),
        }  # fmt: skip
        case["verdict"] = _overall(case["hazards"])
        from ..runner.run import _jsonable

        (stage / "safety_case.json").write_text(json.dumps(_jsonable(case), indent=2))
        page = render_html(case, stage)
        (stage / "safety_case.html").write_text(page)
        say("safety-case: the PDF (Chromium)")
        print_pdf(stage / "safety_case.html", stage / "safety_case.pdf")
    return case


def _overall(hazards: list[dict]) -> str:
    verdicts = {h["verdict"] for h in hazards}
    if "FAIL" in verdicts:
        return "FAIL"
    return "NOT SHOWN" if "NOT SHOWN" in verdicts else "PASS"


def _strip(evidence: dict, out: Path, stage: Path) -> dict:
    """The evidence as the JSON keeps it: runs by their folder under ``out`` (not the staging
    folder) and their metrics' safety parts."""

    def run(entry):
        m = entry["metrics"]
        keep = {k: m[k] for k in ("pfl", "clamp", "peak_contact_force_n", "servo_overload",
                                  "peak_spring_deflection_deg", "peak_servo_torque_nm",
                                  "recovery_time_s") if k in m}  # fmt: skip
        return {"safe": entry["safe"], "failures": entry["failures"],
                "command": entry["command"].replace(str(stage), str(out)),
                "out": entry["out"].replace(str(stage), str(out)), "metrics": keep}  # fmt: skip

    out_ev = {key: {n: run(e) for n, e in evidence[key].items()}
              for key in ("scenarios", "clamping")}  # fmt: skip
    for key in ("campaign", "power_loss", "validation", "identification"):
        out_ev[key] = evidence.get(key)
    return out_ev


def _figure_data(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode()


def render_html(case: dict, folder: Path) -> str:
    """The case as one HTML page, every number from ``case`` (the JSON beside it), every figure
    embedded with the command that made it."""
    e = html.escape

    def table(rows, head):
        body = "".join("<tr>" + "".join(f"<td>{e(str(c))}</td>" for c in row) + "</tr>"
                       for row in rows)  # fmt: skip
        return ("<table><tr>" + "".join(f"<th>{e(h)}</th>" for h in head) + "</tr>" + body
                + "</table>")  # fmt: skip

    def figure(path: Path, caption: str, command: str) -> str:
        if not path.is_file():
            return f"<p class=missing>figure {e(path.name)} was not written</p>"
        return (f"<figure><img src='{_figure_data(path)}'><figcaption>{e(caption)} "
                f"<code>{e(command)}</code></figcaption></figure>")  # fmt: skip

    robot, ev = case["robot"], case["evidence"]
    colour = {"PASS": "pass", "FAIL": "fail", "NOT SHOWN": "open"}
    parts = [f"<h1>Safety case: {e(robot['name'])}</h1>",
             f"<p class='verdict {colour[case['verdict']]}'>Overall: {e(case['verdict'])}</p>",
             f"<p>Made by <code>{e(case['command'])}</code>. Every number here is in "
             "<code>safety_case.json</code> beside this page. Standards: "
             f"{e(case['standards'])}.</p>"]  # fmt: skip
    parts.append("<h2>1. The robot and its SEAs</h2>")
    parts.append(f"<p>{e(robot['description'])} ({e(robot['urdf'])}); controller "
                 f"{e(robot['controller'])}; rigid servos: "
                 f"{e(', '.join(robot['rigid_servos']) or 'none')}; edges filleted "
                 f"{robot['edge_radius_mm']:g} mm.</p>")  # fmt: skip
    parts.append(table([(s["name"], s["servo"], f"{s['cap_nm']:.3f}", f"{s['ks_nm_per_deg']:.4g}",
                         f"{s['tau0_nm']:.3g}", f"{s['design_deflection_deg']:g}")
                        for s in robot["seas"]],
                       ["SEA", "servo", "cap [N m]", "Ks [N m/deg]", "tau0 [N m]",
                        "design deflection [deg]"]))  # fmt: skip
    parts.append("<h2>2. Hazards, limits, evidence, verdicts</h2>")
    parts.append(table([(h["id"], h["hazard"], h["limit"], "; ".join(h["evidence"])
                         + (f" ({h['note']})" if h.get("note") else ""), h["verdict"])
                        for h in case["hazards"]],
                       ["", "hazard", "limit", "evidence", "verdict"]))  # fmt: skip
    parts.append("<h2>3. Evidence</h2><h3>The scenarios</h3>")
    rows = []
    for name, run in ev["scenarios"].items():
        pfl = run["metrics"].get("pfl") or {}
        margins = ", ".join(f"{r.replace('_', ' ')} {pfl['by_region'][r]['min_margin_m_s']:+.2f}"
                            for r in pfl.get("regions_judged", [])
                            if pfl["by_region"][r].get("min_margin_m_s") is not None)  # fmt: skip
        contact = pfl.get("contact") or {}
        pressure = "-"
        if contact.get("pressure_n_per_cm2") is not None:
            pressure = (f"{contact['pressure_n_per_cm2']:.1f} vs "
                        f"{contact['pressure_limit_n_per_cm2']:.0f} N/cm2 "
                        f"({contact.get('pressure_area', '')})")  # fmt: skip
        rows.append((name, "SAFE" if run["safe"] else "UNSAFE: " + "; ".join(run["failures"]),
                     margins, pressure, run["command"]))  # fmt: skip
    parts.append(table(rows, ["scenario", "verdict", "PFL margins [m/s]", "contact pressure",
                              "command"]))  # fmt: skip
    pressure_rows = []
    for name, run in ev["scenarios"].items():
        impacts = (run["metrics"].get("pfl") or {}).get("impact_pressure") or {}
        for checks in impacts.values():
            for c in checks:
                pressure_rows.append((name, c["area"].replace("_", " "), c["surface"],
                                      f"{c['force_n']:.0f}", f"{c['pressure_n_per_cm2']:.0f}",
                                      f"{c['pressure_limit_n_per_cm2']:.0f}",
                                      "pass" if c["pass"] else "FAIL"))  # fmt: skip
    parts.append(
        "<h3>Pressure per body area from the robot's surfaces</h3><p>A head-on impact "
        "at the gesture's speed, F = |v| sqrt(mu K), on each area from each link's "
        "sharpest surface (Hertz on the area's tissue), the worst link's.</p>"
    )
    parts.append(table(pressure_rows, ["scenario", "area", "surface", "force [N]",
                                       "pressure [N/cm2]", "transient limit", ""]))  # fmt: skip
    for name, run in ev["scenarios"].items():
        parts.append(figure(Path(run["out"].replace(str(case_out(case)), str(folder)))
                            / "body_map.png", f"{name}: the body map (margin per region).",
                            run["command"]))  # fmt: skip
    parts.append("<h3>Clamping</h3>")
    crows = []
    for key, run in ev["clamping"].items():
        c = run["metrics"]["clamp"]
        worst = max(c["pressure_by_area"], key=lambda x: x["pressure_n_per_cm2"]
                    / max(x["pressure_limit_n_per_cm2"], 1e-9), default=None)  # fmt: skip
        crows.append((key.replace("_", " "), c["joint"], c["region"].replace("_", " "),
                      f"{c['lever_m'] * 100:.0f} cm", f"{c['peak_force_n']:.1f}",
                      f"{c['held_force_n']:.1f}", f"{c['quasi_static_limit_n']:.0f}",
                      f"{c['closed_form_force_n']['servo_cap']:.1f}",
                      "-" if worst is None else f"{worst['pressure_n_per_cm2']:.0f} vs "
                      f"{worst['pressure_limit_n_per_cm2']:.0f}",
                      "pass" if c["pass"] else "FAIL", run["command"]))  # fmt: skip
    parts.append(table(crows, ["case", "joint", "body part", "lever", "peak [N]", "held [N]",
                               "limit [N]", "cap's closed form [N]", "pressure [N/cm2]", "",
                               "command"]))  # fmt: skip
    fold = ev["clamping"]["elbow_fold"]
    parts.append(figure(Path(fold["out"].replace(str(case_out(case)), str(folder))) / "clamp.png",
                        "The elbow fold's contact force.", fold["command"]))  # fmt: skip
    camp = ev.get("campaign")
    parts.append("<h3>Campaign</h3>")
    if camp:
        parts.append(f"<p>{camp['rows']} people, {camp['safe']} safe. <code>{e(camp['command'])}"
                     "</code></p>")  # fmt: skip
        parts.append(table([(k, f"{v:.3f}") for k, v in camp["pass_rate"].items()
                            if v is not None], ["criterion", "pass rate"]))  # fmt: skip
        if camp.get("pfl"):
            parts.append(table([(r, f"{v['pass_rate']:.3f}",
                                 f"{v.get('min_margin_m_s', math.nan):+.3f}",
                                 f"{v.get('median_margin_m_s', math.nan):+.3f}")
                                for r, v in camp["pfl"]["by_region"].items()],
                               ["body region", "PFL pass rate", "smallest margin [m/s]",
                                "median margin [m/s]"]))  # fmt: skip
    else:
        parts.append("<p>No campaign (--samples 0).</p>")
    val = ev["validation"]
    parts.append("<h3>Validation against MuJoCo</h3>")
    if val.get("run"):
        parts.append(f"<p><code>{e(val['command'])}</code></p>")
        parts.append(table([(c["name"], f"{c['value']:.3g}", f"{c['bound']:.3g}", c["unit"],
                             "pass" if c["pass"] else "FAIL") for c in val["checks"]],
                           ["check", "value", "bound", "unit", ""]))  # fmt: skip
    else:
        parts.append(f"<p>Not run: {e(val['why'])}.</p>")
    ident = ev.get("identification")
    parts.append("<h3>Identification</h3>")
    if ident:
        parts.append(f"<p><code>{e(ident['command'])}</code></p>")
        parts.append(table([(k, f"{v['value']:.4g}", f"[{v['low']:.4g}, {v['high']:.4g}]",
                             v["unit"]) for k, v in ident["intervals"].items()],
                           ["parameter", "value", "95 %", "unit"]))  # fmt: skip
    else:
        parts.append(
            "<p>No recording given (--recording): the servo and spring are the "
            "datasheet's and the design's.</p>"
        )
    loss = ev["power_loss"]
    parts.append("<h3>Loss of power</h3>")
    parts.append(
        table(
            [
                (
                    n,
                    f"{j['gravity_nm']:.3f}",
                    f"{j['holding_friction_nm']:.3f}",
                    "holds" if j["holds"] else "falls",
                )
                for n, j in loss["joints"].items()
            ],
            ["servo", "weight at the grip [N m]", "gear friction [N m]", ""],
        )
    )
    parts.append(
        "<h2>4. Assumptions</h2><ul>"
        + "".join(f"<li>{e(a)}</li>" for a in case["assumptions"])
        + "</ul>"
    )
    parts.append("<h2>5. Verdict per hazard</h2>")
    parts.append(table([(h["id"], h["hazard"], h["verdict"]) for h in case["hazards"]],
                       ["", "hazard", "verdict"]))  # fmt: skip
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto;font-size:12px}"
             "table{border-collapse:collapse;margin:8px 0}td,th{border:1px solid #bbb;"
             "padding:3px 6px;vertical-align:top}th{background:#eee}code{font-size:10px}"
             "figure img{max-width:520px}.verdict{font-size:16px;font-weight:bold}"
             ".pass{color:#176c2a}.fail{color:#b00020}.open{color:#a35a00}")  # fmt: skip
    return (f"<!doctype html><html><head><meta charset='utf-8'><title>Safety case: "
            f"{e(robot['name'])}</title><style>{style}</style></head><body>"
            + "\n".join(parts) + "</body></html>")  # fmt: skip


def case_out(case: dict) -> str:
    """The folder the case's run paths are written under (its runs/ parent)."""
    first = next(iter(case["evidence"]["clamping"].values()))["out"]
    return str(Path(first).parent.parent)


def print_pdf(page: Path, pdf: Path) -> None:
    """Chromium's print to PDF of ``page`` (headless, no sandbox as root needs; a temporary
    profile)."""
    browser = next((shutil.which(b) for b in CHROMIUM if shutil.which(b)), None)
    if browser is None:
        raise SeaArmError(
            "safety-case: no Chromium to print the PDF with (Debian: apt install chromium); "
            "nothing was written"
        )
    with tempfile.TemporaryDirectory() as profile:
        done = subprocess.run(
            [browser, "--headless", "--no-sandbox", "--disable-gpu", f"--user-data-dir={profile}",
             "--no-pdf-header-footer", f"--print-to-pdf={pdf}", page.resolve().as_uri()],
            capture_output=True, text=True, timeout=180,
        )  # fmt: skip
    if done.returncode != 0 or not pdf.is_file() or pdf.stat().st_size == 0:
        raise SeaArmError(f"safety-case: Chromium could not print the PDF ({done.stderr[-300:]})")
