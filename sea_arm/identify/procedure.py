"""``identify(recording)``: every fit the recording allows, and the fitted model run back over it.

The fits are independent where they can be (Ks and the servo's holding stiffness from the same
holds, the cap from the load test), and the damping uses Ks. What a recording cannot give is
listed in ``missing`` with what to record for it, never guessed. The identified model is then
run over the recording's own goals and hung torques (:mod:`sea_arm.actuator.lumped`: the servo's
rotor with the datasheet's reflected inertia, the output with the ring-down's inertia) so the figure
and ``replay_rms`` show how well it reproduces what was measured.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..actuator.lumped import LumpedSea
from ..actuator.servo import FRICTION_SMOOTHING_RAD_S, DynamixelServo
from ..actuator.spring import SpringModel
from ..catalogue.dynamixel import DYNAMIXEL, REGISTER_FULL_SCALE
from ..config.schema import ServoConfig
from .fits import (
    Estimate,
    MissingDataError,
    ServoFit,
    StiffnessFit,
    fit_cap,
    fit_servo,
    fit_stiffness,
)
from .gear import (
    GearFit,
    crossings,
    fit_backlash,
    fit_friction,
    fit_latency,
    goal_steps,
    ramps,
)
from .recording import Recording
from .ringdown import DampingFit, fit_damping
from .windows import Hold, Release, holds, releases, torque_tolerance

REPLICATES = 200  # bootstrap replicates of the damping fit (the line fits take 10x as many)
REPLAY_STEP_S = 5e-4  # integration step of the replay [s]: stable on the spring's hard stop


@dataclass
class Identification:
    recording: Recording
    holds: list[Hold]
    releases: list[Release]
    stiffness: StiffnessFit | None = None
    servo: ServoFit | None = None
    cap: Estimate | None = None
    damping: DampingFit | None = None
    missing: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    gear: GearFit | None = None  # latency, friction, backlash
    replay: dict | None = None  # time, simulated servo and spring angles [s, rad]
    replay_rms_deg: dict | None = None

    @property
    def stall_torque_nm(self) -> float:
        facts = self.recording.facts
        return DYNAMIXEL[facts.servo_model].at_supply(facts.supply_v)[0]

    def torque_limit_register(self) -> int | None:
        """The Torque Limit register nearest the fitted cap (datasheet stall torque)."""
        if self.cap is None:
            return None
        value = round(self.cap.value / self.stall_torque_nm * REGISTER_FULL_SCALE)
        return int(min(max(value, 1), REGISTER_FULL_SCALE))

    def p_gain_register(self) -> int | None:
        if self.servo is None:
            return None
        return int(min(max(round(self.servo.p_gain.value), 1), 254))


def identify(rec: Recording, seed: int = 0, replicates: int = REPLICATES) -> Identification:
    """Fit what ``rec`` allows; all randomness from ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    found = holds(rec)
    out = Identification(rec, found, releases(rec, found))
    facts = rec.facts
    if rec.true_angles:
        out.warnings.append(
            "the log holds the simulator's true angles, not sensor readings "
            "(run bench-identify, or record readings on hardware)"
        )
    if rec.applied_torque_nm is None:
        out.missing.append(
            "Ks, servo stiffness, cap and damping: no applied torque in the "
            "recording (add an applied_torque_nm or mass_g column)"
        )
        return out
    line_replicates = 10 * replicates
    try:
        out.stiffness = fit_stiffness(found, facts.design_deflection_rad, rng, line_replicates)
    except MissingDataError as why:
        out.missing.append(str(why))
    try:
        out.servo = fit_servo(found, facts.servo_model, facts.supply_v, rng, line_replicates)
    except MissingDataError as why:
        out.missing.append(str(why))
    try:
        out.cap, warnings = fit_cap(found)
        out.warnings += warnings
    except MissingDataError as why:
        out.missing.append(str(why))
    if out.stiffness is None:
        out.missing.append("damping: needs Ks")
    else:
        try:
            out.damping = fit_damping(
                rec, out.releases, out.stiffness, facts.design_deflection_rad, rng, replicates
            )
            if out.damping.samples_per_decay < 5.0:
                out.warnings.append(
                    f"damping: only {out.damping.samples_per_decay:.1f} samples per decay time; "
                    "record faster or add inertia to the output"
                )
        except MissingDataError as why:
            out.missing.append(str(why))
    if out.stiffness and out.servo and out.cap and out.damping:
        out.gear = fit_gear(out, rng, line_replicates)
        out.missing += out.gear.missing
        out.replay = replay(out)
        t = out.replay["time_s"] + (out.gear.latency.value if out.gear.latency else 0.0)
        servo_err = np.interp(rec.time_s, t, out.replay["servo_rad"]) - rec.servo_rad
        spring_err = np.interp(rec.time_s, t, out.replay["spring_rad"]) - rec.spring_rad
        out.replay_rms_deg = {
            "servo_deg": float(np.degrees(np.sqrt(np.mean(servo_err**2)))),
            "spring_deg": float(np.degrees(np.sqrt(np.mean(spring_err**2)))),
        }
    return out


def fit_gear(ident: Identification, rng: np.random.Generator, replicates: int) -> GearFit:
    """Latency, friction and backlash (:mod:`.gear`), each fit using the others' last values:
    latency from the slow pushes (no friction, no backlash yet), friction with that latency,
    backlash with both; then all three again."""
    rec, gear = ident.recording, GearFit()
    tol = torque_tolerance(rec.applied_torque_nm)
    facts = rec.facts
    stall, speed = DYNAMIXEL[facts.servo_model].at_supply(facts.supply_v)
    found_ramps, steps = ramps(rec, tol), goal_steps(rec, tol)
    crossing_windows = crossings(rec, tol)
    latency, backlash = 0.0, 0.0
    for _ in range(2):  # each fit with the others' last values: twice is enough
        gear.missing = []
        try:
            gear.latency = fit_latency(
                rec,
                steps,
                lambda a, b, side, bl=backlash: replay(
                    ident, a, b, bl, latency=0.0, rotor_side=side
                ),
            )
            latency = gear.latency.value
        except MissingDataError as why:
            gear.missing.append(str(why))
        try:
            gear.coulomb, gear.viscous, gear.ramps = fit_friction(
                rec, found_ramps, ident.servo.holding_stiffness.value, stall / speed,
                latency, rng, replicates,
                (gear.latency.high - gear.latency.low) / 3.92 if gear.latency else 0.0,
            )  # fmt: skip
            ident.gear = gear  # the next replays carry the friction
        except MissingDataError as why:
            gear.missing.append(str(why))
        try:
            gear.backlash = fit_backlash(
                rec, crossing_windows,
                lambda a, b, bl, lt=latency: replay(ident, a, b, bl, latency=lt), latency,
            )  # fmt: skip
            backlash = gear.backlash.value
        except MissingDataError as why:
            gear.missing.append(str(why))
    return gear


def yield_friction_nm(ident: Identification) -> tuple[float, float]:
    """The gear train's friction a yield in the load test overcomes besides the motor's cap
    [N m], and the most it can be: the identified law at the smallest yield's creep speed
    (a simulated recording's friction is smoothed over the speed its integrator step sets, a
    real one's is Coulomb's as soon as it moves), and the Coulomb interval's top."""
    gear = ident.gear
    if gear is None or gear.coulomb is None:
        return 0.0, 0.0
    coulomb, viscous = max(gear.coulomb.value, 0.0), max(gear.viscous.value, 0.0)
    rec = ident.recording
    top = ident.cap.high - 1e-12
    above = [h for h in ident.holds if h.verdict == "yielded" and abs(h.torque_nm) >= top]
    creep = 0.0
    if above:
        h = min(above, key=lambda h: abs(h.torque_nm))
        creep = abs(h.drift_rad) / max(float(rec.time_s[h.stop - 1] - rec.time_s[h.watch]), 1e-9)
    sheet = DYNAMIXEL[rec.facts.servo_model]
    step = rec.integrator_step_s or 0.0
    smoothing = max(FRICTION_SMOOTHING_RAD_S, coulomb * step / max(sheet.armature_kg_m2, 1e-9))
    engaged = coulomb * math.tanh(creep / smoothing) + viscous * creep
    return engaged, max(gear.coulomb.high, engaged)


def motor_cap(ident: Identification) -> Estimate:
    """The motor's torque cap: the load test's bracket less the friction its yield overcame
    (:func:`yield_friction_nm`); the interval from the bracket less the most that friction can
    be to the bracket's top (none of it)."""
    engaged, most = yield_friction_nm(ident)
    cap = ident.cap
    if not engaged and not most:
        return cap
    # the interval spans what friction the yield may have overcome: none to Coulomb's most
    return Estimate(cap.value - engaged, cap.low - most, cap.high, cap.unit,
                    cap.method + "; less the gear train's friction at the yield's creep speed",
                    cap.n)  # fmt: skip


def motor_cap_nm(ident: Identification) -> float:
    return motor_cap(ident).value


def identified_servo(ident: Identification, backlash_rad: float | None = None) -> DynamixelServo:
    """The servo as fitted: its registers' nearest values, then its continuous P and cap, and
    the gear train's friction and backlash where they were fitted (else none)."""
    facts = ident.recording.facts
    gear = ident.gear
    coulomb = max(gear.coulomb.value, 0.0) if gear and gear.coulomb else 0.0
    viscous = max(gear.viscous.value, 0.0) if gear and gear.viscous else 0.0
    if backlash_rad is None:
        backlash_rad = gear.backlash.value if gear and gear.backlash else 0.0
    cfg = ServoConfig(
        model=facts.servo_model,
        supply_v=facts.supply_v,
        torque_limit=ident.torque_limit_register(),
        p_gain=ident.p_gain_register(),
        coulomb_friction_nm=coulomb,
        viscous_friction_nm_s_per_rad=viscous,
        backlash_deg=math.degrees(backlash_rad),
    )
    servo = DynamixelServo(cfg, -math.inf, math.inf, quantised=True, dt_s=REPLAY_STEP_S)
    servo.kp = ident.servo.p_gain.value / 8.0  # protocol 1.0: Kp = P/8
    servo.max_torque_nm = motor_cap_nm(ident)
    return servo


def identified_spring(ident: Identification) -> SpringModel:
    facts = ident.recording.facts
    ks = ident.stiffness.ks.value
    return SpringModel(
        ks,
        ident.damping.damping.value,
        facts.hard_stop_rad,
        ks * facts.hard_stop_stiffness_ratio,
        facts.design_deflection_rad,
    )


def replay(ident: Identification, start: int = 0, stop: int | None = None,
           backlash_rad: float | None = None, latency: float | None = None,
           rotor_side: float | None = None) -> dict:  # fmt: skip
    """The identified actuator driven by the recording's goals and hung torques (both held
    between samples), from rest at sample ``start`` (the readings there, ``latency`` [s] later:
    they are that old; the rotor ``rotor_side`` x half the backlash behind the horn, if given)
    to ``stop``; returns time, servo reading and spring encoder reading
    (deflection plus the fitted zero) [s, rad], as the hardware has them (not delayed)."""
    rec = ident.recording
    facts = rec.facts
    servo = identified_servo(ident, backlash_rad)
    offset = ident.stiffness.offset_rad
    if latency is None:
        gear = ident.gear
        latency = gear.latency.value if gear and gear.latency else 0.0
    stop = len(rec.time_s) if stop is None else stop
    first = min(int(np.searchsorted(rec.time_s, rec.time_s[start] + latency)), stop - 1)
    sea = LumpedSea(
        servo,
        identified_spring(ident),
        DYNAMIXEL[facts.servo_model].armature_kg_m2,
        ident.damping.output_inertia_kg_m2,
    )
    sea.reset(rec.servo_rad[first], rec.servo_rad[first] + rec.spring_rad[first] - offset)
    if sea.half_backlash_rad and rotor_side is not None:  # where the rotor sits in the band
        sea.motor_rad = rec.servo_rad[first] - rotor_side * sea.half_backlash_rad
    servo.reset(float(rec.goal_rad[start]))
    t_out, servo_out, spring_out = [], [], []
    t = float(rec.time_s[start])
    torque = rec.applied_torque_nm
    for k in range(start, stop):
        end = float(rec.time_s[k + 1]) if k + 1 < len(rec.time_s) else t + REPLAY_STEP_S
        servo.set_goal(float(rec.goal_rad[k]))
        t_out.append(t)
        servo_out.append(sea.horn_rad)
        spring_out.append(sea.deflection_rad + offset)
        external = float(torque[k])
        while t < end - 1e-12:
            step = min(REPLAY_STEP_S, end - t)
            sea.step(step, external)
            t += step
    return {
        "time_s": np.array(t_out),
        "servo_rad": np.array(servo_out),
        "spring_rad": np.array(spring_out),
    }
