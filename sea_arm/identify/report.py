"""What ``sea-arm identify`` writes: ``identified.toml`` (a ``--config`` file),
``identification.json`` (every number, with its interval and method) and ``identification.png``
(measured vs simulated).

The TOML holds what the configuration can take: ``springs.J.ks_nm_per_deg`` and
``damping_nm_s_per_rad`` (rounded to 4 significant digits), ``servos.J.p_gain`` and
``torque_limit`` as the nearest register values (with the model and supply they are meant for);
the continuous fits and their 95 % intervals are in its comments and in the JSON.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .procedure import Identification, motor_cap, motor_cap_nm

DEG = 180.0 / math.pi


def _sig(value: float, digits: int = 4) -> float:
    return float(f"{value:.{digits}g}")


def _estimate(est, scale: float = 1.0, unit: str | None = None) -> dict:
    return {
        "value": est.value * scale,
        "low": est.low * scale,
        "high": est.high * scale,
        "unit": unit or est.unit,
        "method": est.method,
        "n": est.n,
    }


def to_json(ident: Identification) -> dict:
    rec = ident.recording
    facts = rec.facts
    out: dict = {
        "source": rec.source,
        "joint": facts.joint,
        "recording": {
            "samples": int(len(rec.time_s)),
            "duration_s": float(rec.time_s[-1] - rec.time_s[0]),
            "rate_hz": rec.rate_hz,
            "readings": "simulator true angles" if rec.true_angles else "sensor readings",
            "holds": len(ident.holds),
            "holds_held": sum(h.verdict == "held" for h in ident.holds),
            "holds_yielded": sum(h.verdict == "yielded" for h in ident.holds),
            "holds_unclear": sum(h.verdict == "unclear" for h in ident.holds),
            "releases": len(ident.releases),
        },
        "bench": {
            "servo_model": facts.servo_model,
            "supply_v": facts.supply_v,
            "p_gain_written": facts.p_gain,
            "torque_limit_written": facts.torque_limit,
            "design_deflection_deg": math.degrees(facts.design_deflection_rad),
        },
        "identified": {},
        "registers": {},
        "believed": {},
        "missing": ident.missing,
        "warnings": ident.warnings,
    }
    found = out["identified"]
    if ident.stiffness is not None:
        found["ks_nm_per_deg"] = _estimate(ident.stiffness.ks, 1.0 / DEG, "N m/deg")
        found["ks_r2"] = ident.stiffness.r2
        found["spring_encoder_zero_deg"] = math.degrees(ident.stiffness.offset_rad)
    if ident.damping is not None:
        d = ident.damping
        found["damping_nm_s_per_rad"] = _estimate(d.damping)
        found["natural_frequency_hz"] = _estimate(d.natural_frequency_hz)
        found["damping_ratio"] = _estimate(d.damping_ratio)
        found["output_inertia_kg_m2"] = d.output_inertia_kg_m2
        found["ring_downs"] = d.rings
        found["ring_samples_per_decay"] = d.samples_per_decay
        found["ring_residual_rms_deg"] = math.degrees(d.residual_rms_rad)
        found["ring_plant_model"] = d.plant_model
        found["ring_quantisation_bias"] = d.quantisation_bias
    if ident.servo is not None:
        found["servo_holding_stiffness_nm_per_rad"] = _estimate(ident.servo.holding_stiffness)
        found["p_gain"] = _estimate(ident.servo.p_gain)
        out["registers"]["p_gain"] = ident.p_gain_register()
    if ident.cap is not None:
        found["torque_cap_nm"] = _estimate(motor_cap(ident))
        found["load_test_yield_nm"] = _estimate(ident.cap)
        reg = motor_register(ident)
        out["registers"]["torque_limit"] = reg
        out["registers"]["torque_limit_cap_nm"] = reg / 1023.0 * ident.stall_torque_nm
    gear = ident.gear
    if gear is not None:
        if gear.latency is not None:
            found["latency_ms"] = _estimate(gear.latency, 1e3, "ms")
        if gear.coulomb is not None:
            found["coulomb_friction_nm"] = _estimate(gear.coulomb)
            found["viscous_friction_nm_s_per_rad"] = _estimate(gear.viscous)
            found["friction_ramps"] = [{"speed_rad_s": w, "friction_nm": f} for w, f in gear.ramps]

        if gear.backlash is not None:
            found["backlash_deg"] = _estimate(gear.backlash, DEG, "deg")
    if facts.believed_ks_nm_per_rad is not None:
        out["believed"]["ks_nm_per_deg"] = facts.believed_ks_nm_per_rad / DEG
    if facts.believed_damping_nm_s_per_rad is not None:
        out["believed"]["damping_nm_s_per_rad"] = facts.believed_damping_nm_s_per_rad
    out["believed"]["torque_cap_nm"] = facts.torque_limit / 1023.0 * ident.stall_torque_nm
    if ident.replay_rms_deg is not None:
        out["replay_rms_deg"] = ident.replay_rms_deg
    return out


def plain(value):
    """``value`` with numpy scalars as Python numbers and non-finite floats as None (JSON)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def to_toml(ident: Identification) -> str:
    """A ``--config`` file for any scenario on the recording's joint."""
    rec, j = ident.recording, ident.recording.facts.joint
    lines = [
        f"# sea-arm identify: the {j} SEA fitted from {rec.source}",
        f"# ({len(rec.time_s)} samples over {rec.time_s[-1] - rec.time_s[0]:.1f} s at "
        f"{rec.rate_hz:.0f} Hz). Use it with any scenario on this joint, e.g.",
        "#   sea-arm run bench-fixed --config identified.toml",
        "# Fitted values (continuous) with their 95 % intervals:",
    ]
    spring, servo = [], []
    if ident.stiffness is not None:
        ks = ident.stiffness.ks
        lines.append(
            f"#   Ks        {ks.value / DEG:.5f} N m/deg  [{ks.low / DEG:.5f}, "
            f"{ks.high / DEG:.5f}]  ({ks.n} holds)"
        )
        spring.append(f"ks_nm_per_deg = {_sig(ks.value / DEG)}")
    if ident.damping is not None:
        c = ident.damping.damping
        lines.append(
            f"#   damping   {c.value:.5f} N m s/rad  [{c.low:.5f}, {c.high:.5f}]  "
            f"({ident.damping.rings} ring-downs)"
        )
        spring.append(f"damping_nm_s_per_rad = {_sig(c.value)}")
    if ident.servo is not None:
        p = ident.servo.p_gain
        lines.append(
            f"#   P gain    {p.value:.2f}  [{p.low:.2f}, {p.high:.2f}]  (register "
            f"{ident.p_gain_register()})"
        )
        servo.append(f"p_gain = {ident.p_gain_register()}")
    if ident.cap is not None:
        cap = motor_cap(ident)
        reg = motor_register(ident)
        lines.append(
            f"#   cap       {cap.value:.4f} N m  [{cap.low:.4f}, {cap.high:.4f}]  "
            f"(Torque Limit register {reg}: {reg / 1023 * ident.stall_torque_nm:.4f} "
            f"N m; the load test yielded at {ident.cap.low:.4f}-{ident.cap.high:.4f})"
        )
        servo.append(f"torque_limit = {reg}")
    gear, plant = ident.gear, []
    if gear is not None and gear.coulomb is not None:
        tc, b = gear.coulomb, gear.viscous
        lines.append(
            f"#   Coulomb   {tc.value:.4f} N m  [{tc.low:.4f}, {tc.high:.4f}]  ({tc.n} ramps)"
        )
        lines.append(f"#   viscous   {b.value:.5f} N m s/rad  [{b.low:.5f}, {b.high:.5f}]")
        servo.append(f"coulomb_friction_nm = {_sig(max(tc.value, 0.0))}")
        servo.append(f"viscous_friction_nm_s_per_rad = {_sig(max(b.value, 0.0))}")
        # the measured friction, even where it came out nil, never the published one
        plant.append("published_friction = false")
    if gear is not None and gear.backlash is not None:
        bl = gear.backlash
        lines.append(
            f"#   backlash  {bl.value * DEG:.3f} deg  [{bl.low * DEG:.3f}, "
            f"{bl.high * DEG:.3f}]  ({bl.n} crossings)"
        )
        servo.append(f"backlash_deg = {_sig(bl.value * DEG)}")
    if gear is not None and gear.latency is not None:
        lt = gear.latency
        lines.append(
            f"#   latency   {lt.value * 1e3:.2f} ms  [{lt.low * 1e3:.2f}, "
            f"{lt.high * 1e3:.2f}]  ({lt.n} goal steps)"
        )
        plant.append(f"latency_ms = {_sig(lt.value * 1e3, 3)}")
    for why in ident.missing:
        lines.append(f"# not identified: {why}")
    for text in ident.warnings:
        lines.append(f"# warning: {text}")
    if spring:
        lines += ["", f"[springs.{j}]", *spring]
    if servo:
        facts = rec.facts
        lines += [
            "",
            f"[servos.{j}]",
            f'model = "{facts.servo_model}"',
            f"supply_v = {facts.supply_v}",
            *servo,
        ]
    if plant:
        lines += ["", "[plant]", *plant]
    return "\n".join(lines) + "\n"


def motor_register(ident: Identification) -> int:
    """The Torque Limit register nearest the motor's cap (the yield less Coulomb friction)."""
    value = round(motor_cap_nm(ident) / ident.stall_torque_nm * 1023)
    return int(min(max(value, 1), 1023))


def figure(ident: Identification):
    """Measured vs simulated: servo angle and spring deflection over the recording, the
    torque-deflection line, and the first ring-down."""
    import matplotlib.pyplot as plt

    from ..io.figures import legend_beside

    rec = ident.recording
    fig = plt.figure(figsize=(11, 7.5))
    grid = fig.add_gridspec(3, 2, height_ratios=(1, 1, 1.1))
    ax_servo = fig.add_subplot(grid[0, :])
    ax_spring = fig.add_subplot(grid[1, :], sharex=ax_servo)
    ax_line = fig.add_subplot(grid[2, 0])
    ax_ring = fig.add_subplot(grid[2, 1])
    t = rec.time_s
    ax_servo.plot(t, np.degrees(rec.servo_rad), lw=0.8, label="measured servo")
    ax_spring.plot(t, np.degrees(rec.spring_rad), lw=0.8, label="measured spring encoder")
    if ident.replay is not None:
        r = ident.replay
        rms = ident.replay_rms_deg
        ax_servo.plot(
            r["time_s"],
            np.degrees(r["servo_rad"]),
            lw=0.8,
            ls="--",
            label=f"identified model (RMS {rms['servo_deg']:.2f} deg)",
        )
        ax_spring.plot(
            r["time_s"],
            np.degrees(r["spring_rad"]),
            lw=0.8,
            ls="--",
            label=f"identified model (RMS {rms['spring_deg']:.2f} deg)",
        )
    ax_servo.plot(t, np.degrees(rec.goal_rad), "k:", lw=0.7, label="goal")
    ax_servo.set_ylabel("servo [deg]")
    ax_spring.set_ylabel("deflection [deg]")
    ax_spring.set_xlabel("time [s]")
    for ax in (ax_servo, ax_spring):
        legend_beside(ax)
    if ident.stiffness is not None:
        s = ident.stiffness
        ax_line.plot(np.degrees(s.deflection_rad), s.torque_nm, "o", ms=3, label="holds")
        x = np.linspace(min(0.0, s.deflection_rad.min()), s.deflection_rad.max(), 20)
        ks = s.ks
        ax_line.plot(
            np.degrees(x),
            ks.value * (x - s.offset_rad),
            "-",
            label=f"Ks = {ks.value / DEG:.4f} N m/deg\n[{ks.low / DEG:.4f}, {ks.high / DEG:.4f}]",
        )
        ax_line.legend(fontsize=7)
    ax_line.set_xlabel("deflection [deg]")
    ax_line.set_ylabel("hung torque [N m]")
    ring = ident.releases[0] if ident.releases else None
    if ring is not None:
        span = slice(max(0, ring.start - 20), ring.stop)
        ax_ring.plot(
            t[span] - t[ring.start], np.degrees(rec.spring_rad[span]), ".", ms=3, label="measured"
        )
        if ident.replay is not None:
            r = ident.replay
            inside = (r["time_s"] >= t[span.start]) & (r["time_s"] <= t[ring.stop - 1])
            ax_ring.plot(
                r["time_s"][inside] - t[ring.start],
                np.degrees(r["spring_rad"][inside]),
                "-",
                lw=1.0,
                label="identified model",
            )
        if ident.damping is not None:
            d = ident.damping
            ax_ring.set_title(
                f"c = {d.damping.value:.4f} N m s/rad [{d.damping.low:.4f}, "
                f"{d.damping.high:.4f}], {d.natural_frequency_hz.value:.2f} Hz, "
                f"zeta {d.damping_ratio.value:.3f}",
                fontsize=8,
            )
        ax_ring.legend(fontsize=7)
    ax_ring.set_xlabel("time after the release [s]")
    ax_ring.set_ylabel("deflection [deg]")
    cap = ident.cap
    title = f"sea-arm identify: {rec.facts.joint} from {Path(rec.source).name}"
    if cap is not None:
        title += f"; cap {cap.value:.3f} N m [{cap.low:.3f}, {cap.high:.3f}]"
    if ident.servo is not None:
        title += f"; P {ident.servo.p_gain.value:.1f}"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def write(ident: Identification, stage: Path) -> list[str]:
    """Write the three files into ``stage``; their names."""
    import matplotlib.pyplot as plt

    (stage / "identified.toml").write_text(to_toml(ident))
    (stage / "identification.json").write_text(json.dumps(plain(to_json(ident)), indent=2) + "\n")
    fig = figure(ident)
    fig.savefig(stage / "identification.png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return ["identified.toml", "identification.json", "identification.png"]
