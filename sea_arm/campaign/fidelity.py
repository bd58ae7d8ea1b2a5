"""The fast fidelity's check: a handful of the campaign's own people run at both fidelities, and the
tolerances a fast row must keep to stand for the exact one."""

from __future__ import annotations

from ..config.schema import Config
from .samples import FIDELITIES, run_sample

# the fast-vs-exact tolerances of tests/test_fidelity.py, applied to another robot's handful
FIDELITY_SERVO_TOL = 0.03  # of the servo's cap
FIDELITY_AT_CAP_TOL_S = 0.005  # time at the cap, where a run touches it: a quarter of the
# overload rule's 20 ms, and more than a fast step (2 ms)
FIDELITY_DEFLECTION_TOL = 0.03  # relative
FIDELITY_FORCE_TOL, FIDELITY_FORCE_FLOOR_N = 0.03, 0.2  # relative, or 0.2 N


FIDELITY_CHECK_SAMPLES = 6  # people of the campaign's own seed and population


def fidelity_differences(exact: dict, fast: dict, caps: dict[str, float]) -> list[str]:
    """Where a fast row leaves an exact row's tolerances (empty: it agrees): the verdict, each
    servo's peak torque (of its cap; where either run touches the cap, its time there), each
    spring's peak deflection, the peak contact force."""
    out = []
    if exact["failures"] != fast["failures"]:
        out.append(f"verdict {exact['failures']} vs {fast['failures']}")
    if exact["metrics"] is None or fast["metrics"] is None:
        return out + ([] if exact["metrics"] is fast["metrics"] else ["an error"])
    e, f = exact["metrics"], fast["metrics"]
    for joint, torque in e["peak_servo_torque_nm"].items():
        at_cap = ((e.get("servo_at_cap_s") or {}).get(joint, 0.0),
                  (f.get("servo_at_cap_s") or {}).get(joint, 0.0))  # fmt: skip
        if max(at_cap) > 0.0:
            # a touch of the cap: a peak a step long is not resolved by a longer step; what the
            # verdict reads is the time at the cap against the overload rule (the verdicts
            # above agree), so that time must agree
            if abs(at_cap[0] - at_cap[1]) > FIDELITY_AT_CAP_TOL_S:
                out.append(f"{joint} at its cap {at_cap[1] * 1e3:.0f} vs {at_cap[0] * 1e3:.0f} ms")
            continue
        gap = abs(f["peak_servo_torque_nm"][joint] - torque) / caps[joint]
        if gap > FIDELITY_SERVO_TOL:
            out.append(f"{joint} servo peak {gap:.1%} of its cap apart")
    for joint, peak in e["peak_spring_deflection_deg"].items():
        other = f["peak_spring_deflection_deg"][joint]
        if abs(other - peak) > FIDELITY_DEFLECTION_TOL * abs(peak):
            out.append(f"{joint} deflection {other:.2f} vs {peak:.2f} deg")
    force, other = e["peak_contact_force_n"], f["peak_contact_force_n"]
    if abs(other - force) > max(FIDELITY_FORCE_TOL * force, FIDELITY_FORCE_FLOOR_N):
        out.append(f"contact force {other:.2f} vs {force:.2f} N")
    return out


def _has_friction(config: Config) -> bool:
    """Whether any servo of ``config``'s plant has gear-train friction."""
    if config.plant.friction_scale == 0.0:
        return False
    own = any(s.coulomb_friction_nm or s.viscous_friction_nm_s_per_rad or s.stribeck_friction_nm
              or s.load_friction_ratio for s in config.servos.values())  # fmt: skip
    return own or config.plant.published_friction


def check_fidelity(scenario, fidelity, user_sets, samples_drawn, base: Config) -> dict:
    """Outside what the fast fidelity was validated on (the built-in arm on the ideal servo: with
    the published gear-train friction one of 200 people's deflections came out 7 % off): run a
    seeded handful of the campaign's own samples at both fidelities and keep ``fidelity`` only
    where every pair agrees within the tolerances of tests/test_fidelity.py. Returns the
    outcome for the manifest (``used``: the fidelity the campaign runs at)."""
    if fidelity == "exact" or (base.robot == "arm" and not _has_friction(base)):
        return {"requested": fidelity, "used": fidelity, "checked": False}
    caps = {name: servo.max_torque_nm for name, servo in base.servos.items()}
    handful = samples_drawn[:FIDELITY_CHECK_SAMPLES]
    exact_sets = tuple(user_sets)
    fast_sets = FIDELITIES[fidelity] + tuple(user_sets)
    differences = {}
    for sample in handful:
        found = fidelity_differences(run_sample(scenario, exact_sets, sample),
                                     run_sample(scenario, fast_sets, sample), caps)  # fmt: skip
        if found:
            differences[str(sample.index)] = found
    used = "exact" if differences else fidelity
    return {"requested": fidelity, "used": used, "checked": True, "samples": len(handful),
            "differences": differences}  # fmt: skip


def _check_validated(scenario: str, fidelity: str, base: Config, vary) -> None:
    """A warning when a campaign at ``fidelity`` leaves what tests/test_fidelity.py validated it
    on: the default population and arm (``--vary`` and ``--set`` change them)."""
    import dataclasses
    import warnings

    from ..errors import FidelityWarning
    from ..runner.run import build_config

    # the defaults, and the ideal servo it was validated on (with the published friction the
    # campaign checks a handful against exact first: check_fidelity)
    validated = [build_config(scenario, sets=[*FIDELITIES[fidelity], *extra])
                 for extra in ((), ("plant.published_friction=false",))]  # fmt: skip
    changed = min(
        ([f.name for f in dataclasses.fields(base) if getattr(base, f.name) != getattr(v, f.name)]
         for v in validated),
        key=len,
    )  # fmt: skip
    changed += [f"--vary {name}" for name in vary]
    if changed:
        warnings.warn(
            f"--fidelity {fidelity} was validated against exact on the default population and "
            f"arm; this campaign changes {', '.join(changed)}: its verdicts and peaks are not "
            "validated (with tugs to 12 N the verdicts matched, but one servo peak in 200 came "
            "out 37 % of its cap below exact, near the deflection guard): quote --fidelity "
            "exact numbers",
            FidelityWarning,
            stacklevel=3,
        )
