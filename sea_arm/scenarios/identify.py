"""``bench-identify``: the bench recording that ``sea-arm identify`` fits the actuator from.

The bench SEA with its output axis vertical (gravity off: the arm turns in a horizontal plane),
a pulley of ``radius_m`` on the output and masses hung from a string over it, so that each mass
is a known torque whatever the arm's angle. The servo holds ``reference_deg`` (the controller is
a pass-through: no outer PID, no feedforward, goal = reference) while, in order:

1. **load sweep** (the paper's stiffness test continued into its load test, sections 3.1, 4.1):
   ``mass_g`` masses are hung one at a time, ``step_s`` each, until the servo yields (its
   output creeps away, more than ``yield_deg`` after ``settle_s``): the spring's Ks from the
   deflection under each known torque inside the design range, the servo's holding stiffness
   (effective P gain) from its position error, and a first bracket of its torque cap;
2. **fine load test**: the masses come off, the last load that held goes back on, and
   ``fine_mass_g`` masses are added, ``fine_step_s`` each, until it yields again: the cap to
   one fine mass;
3. **unloading sweep**: loaded back to ``range_deg`` of believed deflection, masses taken off one
   at a time (hysteresis and more stiffness points);
4. **plucks**: ``plucks`` pushes of ``pluck_torque_nm``, alternating in sign, each held
   ``pluck_hold_s`` and released at once (the string cut), ``ring_s`` of free ring-down each:
   the spring's damping;
5. **goal steps** of ``goal_step_deg`` out and back, nobody touching: the servo's own response,
   for checking the identified model, and the bus's latency (how late the readings follow);
6. **friction ramps**: the goal ramped ``ramp_deg`` out and back at each of
   ``ramp_speeds_deg_s`` with ``ramp_load_nm`` hung one way, then again with it hung the other
   way: at a steady speed the servo's position error holds its gear train's friction plus its
   motor's back-EMF and the load (Coulomb from the two directions' difference, viscous from the
   speeds), and the error's shift between the two loads gives the holding stiffness at speed,
   which the viscous term needs. A load keeps the horn pressed on one side of the gear train's
   backlash; with nobody touching it floats in it, and the error with it (0: ramps unloaded);
7. **reversals**: a push of ``reversal_torque_nm`` turned slowly from one side to the other
   (``reversals`` zero crossings at ``reversal_frequency_hz``) while the servo holds: each
   crossing takes the horn across the gear train's backlash, which the servo's encoder sees.

The log holds what a real bench gives: the goal written, the servo's and the spring encoder's
readings (``*.servo_reading_rad``, ``*.spring_reading_rad``, with the configured quantisation and
noise) and the hung torque (``applied_torque_nm``), at the controller rate (500 Hz here: the
ring-down of the bench's 11 Hz spring mode needs tens of samples a period). The simulator's true
angles are logged too, as in every run; ``identify`` reads only the readings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.schema import Config, _check
from ..world.simulation import AxisTorque, Recorder, Simulation
from . import Scenario, ScenarioResult, register

JOINT = "bench"
G_M_PER_S2 = 9.81  # the masses' weight [m/s^2], as in the rig scenarios
RECOVER_S = 1.5  # after a yield, the masses off: the servo returns to its goal [s]
RELOAD_S = 1.0  # loading back to a level in one smooth ramp [s]
CHECK_S = 0.01  # the experimenter watches the output this often [s]
SETTLE_START_S = 0.5  # at rest before anything is hung [s]
RAMP_DWELL_S = 0.4  # at each end of a friction ramp [s]


@dataclass(frozen=True)
class IdentifyParams:
    reference_deg: float = 90.0  # the held angle: 120 deg of travel either way on the bench
    mass_g: float = 100.0  # each mass of the load sweep (0.049 N m at 0.05 m)
    fine_mass_g: float = 20.0  # each mass of the fine load test (0.0098 N m, ~1 % of the cap)
    radius_m: float = 0.05  # the pulley (the paper's 0.05 m flywheel)
    mass_rise_s: float = 0.1  # a mass lowered onto the string, not dropped [s]
    step_s: float = 0.6  # per mass of the sweeps [s]
    fine_step_s: float = 1.0  # per mass of the fine load test [s]
    settle_s: float = 0.3  # after a mass goes on, before watching for a yield [s]
    yield_deg: float = 0.6  # the output creeping this far after settling is a yield
    range_deg: float = 9.0  # the unloading sweep starts at this believed deflection
    max_masses: int = 60  # 2.9 N m of 100 g masses: past an MX-28's stall torque
    pluck_torque_nm: float = 0.5  # 7.5 deg of deflection on the paper's spring
    plucks: int = 6
    pluck_hold_s: float = 0.5  # [s]
    ring_s: float = 0.8  # free ring-down after each release [s]
    goal_step_deg: float = 20.0  # the servo's own step response, out and back
    goal_steps: int = 3  # out-and-back pairs (the latency's fit reads each step's onset)
    ramp_speeds_deg_s: tuple[float, ...] = (5.0, 10.0, 20.0, 40.0)  # () for none
    ramp_deg: float = 60.0  # each ramp's travel, out and back
    # the ramps again with this hung: the servo's error shifts by load / holding stiffness, at
    # speed (no stiction), which the friction's viscous term needs to 0.5 % (0: no loaded ramps)
    ramp_load_nm: float = 0.3
    reversal_torque_nm: float = 0.15  # the slow push's amplitude (2.3 deg on the paper spring)
    reversal_frequency_hz: float = 0.5
    reversals: int = 8  # zero crossings of the slow push (0: none)

    def __post_init__(self):
        for name in (
            "mass_g",
            "fine_mass_g",
            "radius_m",
            "mass_rise_s",
            "step_s",
            "fine_step_s",
            "yield_deg",
            "range_deg",
            "pluck_torque_nm",
            "pluck_hold_s",
            "ring_s",
        ):
            _check(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")
        for name in ("step_s", "fine_step_s"):
            value = getattr(self, name)
            _check(
                value > self.settle_s + self.mass_rise_s + 0.1,
                name,
                value,
                f"longer than mass_rise_s + settle_s + 0.1 s "
                f"({self.mass_rise_s + self.settle_s + 0.1:g} s)",
            )
        _check(
            self.fine_mass_g < self.mass_g,
            "fine_mass_g",
            self.fine_mass_g,
            f"lighter than mass_g ({self.mass_g} g)",
        )
        _check(self.max_masses >= 1, "max_masses", self.max_masses, "an integer >= 1")
        for speed in self.ramp_speeds_deg_s:
            _check(0 < speed <= 200, "ramp_speeds_deg_s", list(self.ramp_speeds_deg_s),
                   "speeds in (0, 200] deg/s, below the servo's no-load speed")  # fmt: skip
        _check(0 < self.ramp_deg <= 90, "ramp_deg", self.ramp_deg, "in (0, 90] deg")
        _check(0 <= self.ramp_load_nm <= 0.6, "ramp_load_nm", self.ramp_load_nm,
               "0-0.6 N m (inside the servo's cap and the spring's range; 0: none)")  # fmt: skip
        _check(self.reversal_torque_nm > 0, "reversal_torque_nm", self.reversal_torque_nm,
               "must be > 0")  # fmt: skip
        _check(0 < self.reversal_frequency_hz <= 5, "reversal_frequency_hz",
               self.reversal_frequency_hz, "in (0, 5] Hz")  # fmt: skip
        _check(self.reversals >= 0, "reversals", self.reversals, "an integer >= 0")
        _check(self.goal_steps >= 1, "goal_steps", self.goal_steps, "an integer >= 1")
        _check(self.plucks >= 1, "plucks", self.plucks, "an integer >= 1")
        _check(
            abs(self.goal_step_deg) < 100,
            "goal_step_deg",
            self.goal_step_deg,
            "within +-100 deg (the bench's travel)",
        )

    def torque_of(self, grams: float) -> float:
        """The torque of ``grams`` hung on the pulley [N m]."""
        return grams / 1000.0 * G_M_PER_S2 * self.radius_m


class HungLoad(AxisTorque):
    """The pulley's load: a torque that ramps between levels; logs itself as
    ``applied_torque_nm`` (what the experimenter knows they hung)."""

    def __init__(self, sim: Simulation, spring_joint: str, radius_m: float):
        super().__init__(spring_joint, self.torque_at, radius_m)
        self.sim = sim  # its clock: a row logs the torque applied from its instant on
        self._from_nm, self._to_nm = 0.0, 0.0
        self._start_s, self._ramp_s = 0.0, 0.0
        self._profile = None

    def set_target(self, time_s: float, torque_nm: float, ramp_s: float) -> None:
        """From ``time_s`` [s], move to ``torque_nm`` [N m] over ``ramp_s`` [s] (0: at once)."""
        self._from_nm = self.torque_at(time_s)
        self._to_nm, self._start_s, self._ramp_s = torque_nm, time_s, ramp_s

    def set_profile(self, profile) -> None:
        """A torque profile [s -> N m] replacing the levels (None: back to them)."""
        self._profile = profile

    def torque_at(self, time_s: float) -> float:
        if self._profile is not None:
            return self._profile(time_s)
        if self._ramp_s <= 0.0 or time_s >= self._start_s + self._ramp_s:
            return self._to_nm
        share = max(0.0, (time_s - self._start_s) / self._ramp_s)
        return self._from_nm + share * (self._to_nm - self._from_nm)

    def record(self, recorder: Recorder) -> None:
        recorder.add("applied_torque_nm", self.torque_at(self.sim.time_s))


@dataclass
class ReadingsProbe:
    """Logs the sensor readings of the last controller period (what a real bench records)."""

    joint: str
    robot: object = None

    def apply(self, sim: Simulation, time_s: float) -> None:
        pass

    def record(self, recorder: Recorder) -> None:
        reading = self.robot.last_readings[self.joint]
        recorder.add(f"{self.joint}.servo_reading_rad", reading.motor_rad)
        recorder.add(f"{self.joint}.spring_reading_rad", reading.spring_rad)


class _Bench:
    """The experimenter: hangs masses, watches for a yield, cuts strings."""

    def __init__(
        self,
        sim: Simulation,
        load: HungLoad,
        recorder: Recorder,
        p: IdentifyParams,
        reference_rad: float,
        progress,
        total_s: float,
    ):
        self.sim, self.load, self.recorder, self.p = sim, load, recorder, p
        self.goal_rad = reference_rad
        self.progress, self.total_s = progress, total_s

    def run(self, duration_s: float) -> None:
        goal = self.goal_rad
        self.sim.run(duration_s, lambda t: ({JOINT: goal}, {}), self.recorder)
        if self.progress is not None:
            self.progress(min(1.0, self.sim.time_s / self.total_s))

    def ramp(self, start_rad: float, end_rad: float, speed_rad_s: float) -> None:
        """The goal from ``start_rad`` to ``end_rad`` at ``speed_rad_s``, then held there."""
        t0 = self.sim.time_s
        duration = abs(end_rad - start_rad) / speed_rad_s
        rate = math.copysign(speed_rad_s, end_rad - start_rad)

        def reference(t: float):
            return {JOINT: start_rad + rate * min(max(t - t0, 0.0), duration)}, {}

        self.sim.run(duration + RAMP_DWELL_S, reference, self.recorder)
        self.goal_rad = end_rad
        if self.progress is not None:
            self.progress(min(1.0, self.sim.time_s / self.total_s))

    def motor_rad(self) -> float:
        return self.sim.robot.joint_positions()[f"{JOINT}_motor"]

    def hang(self, torque_nm: float, step_s: float) -> bool:
        """Hang ``torque_nm`` (ramped in), watch for ``step_s``; True if the servo held. On a
        yield the load comes off at once, as the experimenter catches the masses."""
        p = self.p
        self.load.set_target(self.sim.time_s, torque_nm, p.mass_rise_s)
        self.run(p.mass_rise_s + p.settle_s)
        start = self.motor_rad()
        watched = 0.0
        while watched < step_s - p.mass_rise_s - p.settle_s - 1e-9:
            self.run(CHECK_S)
            watched += CHECK_S
            if abs(self.motor_rad() - start) > math.radians(p.yield_deg):
                self.load.set_target(self.sim.time_s, 0.0, p.mass_rise_s)
                self.run(RECOVER_S)
                return False
        return True

    def sweep_until_yield(self, base_nm: float, per_mass_nm: float, step_s: float) -> float:
        """Add masses on top of ``base_nm`` until the servo yields; the last load held [N m]."""
        held = base_nm
        for n in range(1, self.p.max_masses + 1):
            if not self.hang(base_nm + n * per_mass_nm, step_s):
                return held
            held = base_nm + n * per_mass_nm
        return held


def run_identify(config: Config, progress=None) -> ScenarioResult:
    p: IdentifyParams = config.scenario
    reference = math.radians(p.reference_deg)
    per_mass = p.torque_of(p.mass_g)
    per_fine = p.torque_of(p.fine_mass_g)
    ks_believed = config.springs[JOINT].ks_nm_per_deg
    n_range = max(1, int(ks_believed * p.range_deg / per_mass))
    # rough length for the progress bar (the load test stops where the servo yields)
    cap = config.servos[JOINT].max_torque_nm
    total_s = (
        SETTLE_START_S
        + (cap / per_mass + 1) * p.step_s
        + 2 * RECOVER_S
        + 2 * RELOAD_S
        + (per_mass / per_fine + 1) * p.fine_step_s
        + n_range * p.step_s
        + p.plucks * (p.mass_rise_s * 3 + p.pluck_hold_s + p.ring_s)
        + 2.0 * p.goal_steps
        + sum(2 * (p.ramp_deg / v + RAMP_DWELL_S) for v in p.ramp_speeds_deg_s)
        * (2 if p.ramp_load_nm else 1)
        + (p.reversals / (2 * p.reversal_frequency_hz) + 1.0 if p.reversals else 0.0)
    )
    with Simulation(config) as sim:
        sim.reset({JOINT: reference})
        load = HungLoad(sim, f"{JOINT}_spring", p.radius_m)
        probe = ReadingsProbe(JOINT, sim.robot)
        sim.loads += [load, probe]
        recorder = Recorder()
        bench = _Bench(sim, load, recorder, p, reference, progress, total_s)
        bench.run(SETTLE_START_S)
        # 1. load sweep into the load test
        coarse_held = bench.sweep_until_yield(0.0, per_mass, p.step_s)
        # 2. fine load test from the last load held
        load.set_target(sim.time_s, coarse_held, RELOAD_S)
        bench.run(RELOAD_S + p.settle_s)
        fine_held = bench.sweep_until_yield(coarse_held, per_fine, p.fine_step_s)
        # 3. unloading sweep
        load.set_target(sim.time_s, n_range * per_mass, RELOAD_S)
        bench.run(RELOAD_S)
        for n in range(n_range, -1, -1):
            load.set_target(sim.time_s, n * per_mass, p.mass_rise_s)
            bench.run(p.step_s)
        # 4. plucks: push, hold, cut
        for k in range(p.plucks):
            sign = 1.0 if k % 2 == 0 else -1.0
            load.set_target(sim.time_s, sign * p.pluck_torque_nm, 3 * p.mass_rise_s)
            bench.run(3 * p.mass_rise_s + p.pluck_hold_s)
            load.set_target(sim.time_s, 0.0, 0.0)
            bench.run(p.ring_s)
        # 5. goal steps
        for goal in (reference + math.radians(p.goal_step_deg), reference) * p.goal_steps:
            bench.goal_rad = goal
            bench.run(1.0)
        # 6. friction ramps, out and back at each speed, with a mass hung one way, then the other
        far = reference + math.radians(p.ramp_deg)
        for hung in (-p.ramp_load_nm, p.ramp_load_nm) if p.ramp_load_nm else (0.0,):
            if hung:
                load.set_target(sim.time_s, hung, 2 * p.mass_rise_s)
                bench.run(2 * p.mass_rise_s + p.settle_s)
            for speed in p.ramp_speeds_deg_s:
                bench.ramp(reference, far, math.radians(speed))
                bench.ramp(far, reference, math.radians(speed))
        if p.ramp_load_nm:
            load.set_target(sim.time_s, 0.0, p.mass_rise_s)
            bench.run(p.mass_rise_s + p.settle_s)
        # 7. reversals: a slow push turned from one side to the other, the servo holding
        if p.reversals:
            bench.goal_rad = reference
            t0, w = sim.time_s, 2 * math.pi * p.reversal_frequency_hz
            load.set_target(t0, 0.0, 0.0)
            load.set_profile(lambda t: p.reversal_torque_nm * math.sin(w * (t - t0)))
            bench.run(p.reversals / (2 * p.reversal_frequency_hz) + 0.25 / p.reversal_frequency_hz)
            load.set_profile(None)
            load.set_target(sim.time_s, 0.0, 0.0)
            bench.run(0.5)
        plant_spring = sim.robot.plant_springs[JOINT]
        plant_servo = sim.robot.servos[JOINT]
        plant_cap = plant_servo.max_torque_nm
        plant_latency_ms = sim.robot._read_delay_steps * sim.robot.dt_physics * 1e3
    log = recorder.arrays()
    truth = {  # the simulated hardware, for checking identify (a real bench has no such table)
        "ks_nm_per_deg": plant_spring.stiffness_nm_per_rad * math.pi / 180.0,
        "damping_nm_s_per_rad": plant_spring.damping_nm_s_per_rad,
        "torque_cap_nm": plant_cap,
        "p_gain": config.servos[JOINT].p_gain,
        "coulomb_friction_nm": plant_servo.coulomb_nm,
        "viscous_friction_nm_s_per_rad": plant_servo.viscous_nm_s,
        "backlash_deg": math.degrees(plant_servo.backlash_rad),
        "latency_ms": plant_latency_ms,
    }
    metrics = {
        "joint": JOINT,
        "duration_s": float(log["time_s"][-1]),
        "recording_rate_hz": config.log.rate_hz,
        "torque_per_mass_nm": per_mass,
        "torque_per_fine_mass_nm": per_fine,
        "coarse_load_held_nm": coarse_held,
        "fine_load_held_nm": fine_held,
        "cap_bracket_nm": [fine_held, fine_held + per_fine],
        "plant": truth,
    }
    return ScenarioResult(metrics, log, {"identify_recording": lambda: _figure(log, p)})


def _figure(log, p: IdentifyParams):
    import matplotlib.pyplot as plt

    from ..io.figures import legend_beside

    t = log["time_s"]
    fig, axes = plt.subplots(3, 1, figsize=(9, 6.5), sharex=True)
    axes[0].plot(t, np.degrees(log[f"{JOINT}.goal_rad"]), "k--", lw=0.8, label="goal")
    axes[0].plot(t, np.degrees(log[f"{JOINT}.servo_reading_rad"]), lw=0.8, label="servo reading")
    axes[0].set_ylabel("angle [deg]")
    axes[1].plot(
        t, np.degrees(log[f"{JOINT}.spring_reading_rad"]), lw=0.8, label="spring encoder reading"
    )
    axes[1].set_ylabel("deflection [deg]")
    axes[2].plot(t, log["applied_torque_nm"], color="tab:purple", lw=0.8, label="hung torque")
    axes[2].set_ylabel("torque [N m]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        legend_beside(ax)
    axes[0].set_title(
        "Identification recording: load sweep, fine load test, unloading, plucks, goal steps",
        fontsize=9,
    )
    return fig


register(
    Scenario(
        name="bench-identify",
        robot="bench",
        summary="the recording sea-arm identify fits: load sweep, load test, plucks, goal steps",
        params_type=IdentifyParams,
        run=run_identify,
        defaults={
            "physics": {"gravity_m_per_s2": 0.0},
            "controller": {
                "mode": "sea-pid",
                "kp": 0.0,
                "ki_per_s": 0.0,
                "rate_hz": 500.0,
                "gravity_feedforward": False,
                "velocity_feedforward": False,
            },
            "log": {"rate_hz": 500.0},
        },
    )
)
