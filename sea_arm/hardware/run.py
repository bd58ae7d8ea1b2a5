"""``sea-arm hw run SCENARIO``: a bench scenario on the servos, written as a simulation's run is.

The controller is the simulation's, object for object: a :class:`~sea_arm.robot.SeaRobot` built
from the same configuration (on a private PyBullet client that is never stepped: it holds the
Pinocchio model, the believed spring and servo, the estimator and each joint's
:class:`~sea_arm.control.hybrid.HybridParams`) gives the interaction estimate and the gravity
feedforward, and :func:`~sea_arm.control.hybrid.hybrid_step` the goal, once per controller period,
from the bus's readings instead of PyBullet's. The run:

1. opens the bus, checks the servo's and the encoder's IDs and models, writes the P gain and
   the torque cap, sets the goal where the servo is, arms the torque-off guard
   (:mod:`.guard`), enables torque;
2. moves to the start pose (a minimum-jerk ramp over ``move_s``) and holds it ``settle_s``;
3. lights the servo's LED (the person's cue: the scenario's time line starts) and runs the
   scenario at ``controller.rate_hz``, each period: read, check the limits, estimate, step the
   controller, write the goal, log;
4. torques off (however it ends) and writes ``config.toml``, ``metrics.json`` (the
   scenario's metrics computed as the simulation computes them, plus the bus's timing), ``log.npz``
   (the simulation's columns, the angles being readings), the scenario's figure and
   ``report.html``. An interrupted or tripped run writes what it has, saying so.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..config.build import dump_toml
from ..config.schema import Config
from ..control.hybrid import HybridInputs, HybridState, hybrid_step
from ..control.trajectory import minimum_jerk
from ..errors import ConfigError
from ..io.outputs import staged_folder
from ..robot.feedforward import FEEDFORWARD_ITERATIONS
from .bus import BusError
from .guard import TorqueGuard
from .session import JOINT, BenchOnBus, HardwareLimitError, HardwareOptions, Limits

SCENARIOS = ("bench-fixed", "bench-sine", "bench-sine-disturbed")
OVERRUN_FACTOR = 1.5  # a period that took this many nominal periods is an overrun


def _reference(scenario: str, config: Config, no_load_speed: float):
    """``t -> (arm-angle reference [rad], its rate [rad/s])`` of the scenario, as simulated."""
    from ..scenarios.bench import _sine

    p = config.scenario
    if scenario == "bench-fixed":
        angle = math.radians(p.reference_deg)
        return lambda t: (angle, 0.0)
    sine, _ = _sine(p, no_load_speed, JOINT)

    def reference(t: float) -> tuple[float, float]:
        angles, rates = sine(t)
        return angles[JOINT], rates[JOINT]

    return reference


def run_on_hardware(scenario: str, config: Config, out: Path, options: HardwareOptions,
                    progress=None) -> dict:  # fmt: skip
    """Run ``scenario`` on the bus; returns the metrics (``interrupted`` / ``tripped`` set when
    it did not finish). Raises :class:`HardwareLimitError` after writing the results of a
    tripped run, ``KeyboardInterrupt`` after those of an interrupted one."""
    if scenario not in SCENARIOS:
        raise ConfigError("SCENARIO", scenario, f"a bench scenario: {', '.join(SCENARIOS)}")
    from ..world.simulation import Simulation

    out = Path(out)
    with staged_folder(out) as stage, Simulation(config) as brain_world:
        (stage / "config.toml").write_text(
            f"# sea-arm hw run {scenario}: fully resolved configuration (on {options.port})\n"
            + dump_toml(config)
        )
        result = _run(scenario, config, options, brain_world.robot, progress)
        metrics = _write(scenario, config, options, result, stage, out.name)
    if result["error"] is not None:
        raise result["error"]
    return metrics


def _run(scenario, config, options, robot, progress) -> dict:
    bench = BenchOnBus(config, options)
    params = robot.controller_params[JOINT]
    servo_belief = robot.servos[JOINT]
    cfg = config.controller
    dt = 1.0 / cfg.rate_hz
    duration = config.scenario.duration_s
    reference = _reference(scenario, config, servo_belief.no_load_speed_rad_s)
    rows: list[list[float]] = []
    timing = {"periods": 0, "overruns": 0, "max_period_s": 0.0, "read_s": [], "missed_reads": 0,
              "period_s": []}  # fmt: skip
    found, written, error, state = {}, {}, None, "opening"
    guard = None
    try:
        found = bench.open()
        temperature_limit = bench.get("temperature_limit")
        limits = Limits(config, options, servo_belief.lower_rad, servo_belief.upper_rad,
                        temperature_limit)  # fmt: skip
        # nothing is enabled past a tripped limit
        limits.check(_read(bench, options, 0.0, "before torque on"), 0.0, 0.0)
        written = bench.configure()
        guard = TorqueGuard(bench.bus, [options.servo_id], bench.table["torque_enable"].address,
                            bench.table["led"].address, options.watchdog)  # fmt: skip
        guard.arm()
        bench.put("torque_enable", 1)
        state = "moving to the start pose"
        start_ref, _ = reference(0.0)
        robot.reset({JOINT: start_ref})  # the brain's feedforward and estimator from rest
        ff0 = robot.feedforward({JOINT: start_ref})[0][JOINT]
        goal0 = servo_belief.set_goal(start_ref + ff0)
        first = _read(bench, options, 0.0, "at torque on")
        _move(bench, limits, first.motor_rad, goal0, options, dt)
        state = "running"
        bench.put("led", 1)
        robot.estimator.reset()
        controller_state = HybridState()
        lead = servo_belief.time_constant_s if cfg.velocity_feedforward else 0.0
        ks_belief = robot.springs[JOINT]
        t0 = time.perf_counter()
        last = t0
        n = int(round(duration / dt))
        r, missed = None, 0
        for k in range(n):
            deadline = t0 + k * dt
            while (now := time.perf_counter()) < deadline:
                time.sleep(min(0.0005, deadline - now))
            period = now - last
            last = now
            if k:
                timing["max_period_s"] = max(timing["max_period_s"], period)
                timing["period_s"].append(period)
                timing["overruns"] += period > OVERRUN_FACTOR * dt
            t = k * dt
            before = time.perf_counter()
            try:
                r = bench.read()
                missed = 0
            except BusError as err:  # a lost status packet: hold the last reading, count it
                missed += 1
                timing["missed_reads"] += 1
                if missed > options.max_missed_reads or r is None:
                    raise HardwareLimitError(f"hardware limit at t = {k * dt:.2f} s: {err} "
                                             f"({missed} reads in a row)") from None  # fmt: skip
            timing["read_s"].append(time.perf_counter() - before)
            limits.check(r, t, dt)
            ref, vel = reference(t)
            q = np.array([r.motor_rad, r.spring_rad])  # Pinocchio's order: motor, spring
            tau = robot.estimator.estimate(q)[JOINT]
            ff = 0.0
            if cfg.gravity_feedforward:
                held = ref + controller_state.offset_rad
                ff = robot.feedforward({JOINT: held}, FEEDFORWARD_ITERATIONS)[0][JOINT]
            inputs = HybridInputs(ref, vel, r.motor_rad + r.spring_rad, tau, ff + vel * lead,
                                  r.spring_rad)  # fmt: skip
            command, controller_state = hybrid_step(params, controller_state, inputs, dt)
            goal = servo_belief.set_goal(command.goal_rad)
            bench.write_goal(goal)
            rows.append([t, 1.0, r.motor_rad + r.spring_rad, r.motor_rad, ref,
                         command.reference_modified_rad, goal, float(command.compensating),
                         math.nan, r.spring_rad, -ks_belief.torque(r.spring_rad, 0.0), tau,
                         r.motor_rad, r.spring_rad, r.voltage_v, r.temperature_c,
                         period])  # fmt: skip
            timing["periods"] += 1
            if progress is not None and k % 10 == 0:
                progress((k + 1) / n)
        state = "finished"
    except (HardwareLimitError, KeyboardInterrupt) as stop:
        error = stop
    finally:
        off = guard.release() if guard is not None else _best_effort_off(bench)
        bench.close()
    return {"rows": rows, "timing": timing, "found": found, "written": written, "error": error,
            "state": state, "torque_off": off}  # fmt: skip


def _best_effort_off(bench: BenchOnBus) -> bool:
    """Torque off before the guard was armed (an error while configuring)."""
    from .guard import torque_off

    if not bench.bus.is_open:
        return True
    return torque_off(bench.bus, [bench.options.servo_id], bench.table["torque_enable"].address,
                      bench.table["led"].address)  # fmt: skip


def _read(bench: BenchOnBus, options: HardwareOptions, t: float, when: str):
    """One reading, asked again after a lost status packet up to ``max_missed_reads`` times (as
    the run's loop tolerates them), then a :class:`HardwareLimitError`."""
    for missed in range(options.max_missed_reads + 1):
        try:
            return bench.read()
        except BusError as err:
            if missed == options.max_missed_reads:
                raise HardwareLimitError(
                    f"hardware limit at t = {t:.2f} s ({when}): {err} ({missed + 1} reads in a row)"
                ) from None
    raise AssertionError("unreachable")


def _move(bench, limits, start_rad, goal_rad, options, dt) -> None:
    """A minimum-jerk goal ramp to the start pose, then hold it."""
    steps = max(1, int(round(options.move_s / dt)))
    hold = int(round(options.settle_s / dt))
    t0 = time.perf_counter()
    missed = 0  # lost status packets in a row
    for k in range(steps + hold):
        deadline = t0 + k * dt
        while (now := time.perf_counter()) < deadline:
            time.sleep(min(0.0005, deadline - now))
        share = minimum_jerk(min(1.0, (k + 1) / steps))[0]
        bench.write_goal(start_rad + share * (goal_rad - start_rad))
        t = -options.move_s - options.settle_s + k * dt
        try:
            reading = bench.read()
            missed = 0
        except BusError as err:  # a lost status packet, as in the run: hold, count, then stop
            missed += 1
            if missed > options.max_missed_reads:
                raise HardwareLimitError(
                    f"hardware limit at t = {t:.2f} s (moving to the start pose): {err} "
                    f"({missed} reads in a row)"
                ) from None
            continue
        limits.check(reading, t, dt)


LOG_KEYS = ("time_s", "controller_tick", f"{JOINT}.arm_rad", f"{JOINT}.motor_rad",
            f"{JOINT}.reference_rad", f"{JOINT}.reference_modified_rad", f"{JOINT}.goal_rad",
            f"{JOINT}.mode", f"{JOINT}.servo_torque_nm", f"{JOINT}.spring_rad",
            f"{JOINT}.spring_torque_nm", f"{JOINT}.tau_interaction_nm",
            f"{JOINT}.servo_reading_rad", f"{JOINT}.spring_reading_rad", "servo_voltage_v",
            "servo_temperature_c", "period_s")  # fmt: skip


def _write(scenario, config, options, result, stage: Path, title: str) -> dict:
    from ..io.figures import stamp
    from ..runner.run import _jsonable

    rows = result["rows"]
    log = {k: np.array([row[i] for row in rows], dtype=float) for i, k in enumerate(LOG_KEYS)}
    metrics: dict = {"scenario": scenario, "backend": f"hardware (dynamixel-sdk, {options.port}, "
                     f"protocol {options.protocol}, {options.baud} baud)"}  # fmt: skip
    if len(rows) > 1:
        metrics.update(_metrics(scenario, config, log))
    timing = result["timing"]
    reads = np.array(timing["read_s"]) if timing["read_s"] else np.zeros(1)
    metrics["bus"] = {
        "devices": result["found"],
        "registers_written": result["written"],
        "controller_rate_hz": config.controller.rate_hz,
        "periods": timing["periods"],
        "overruns": timing["overruns"],
        "missed_reads": timing["missed_reads"],
        "max_period_s": timing["max_period_s"],
        "group_read_mean_ms": float(1e3 * reads.mean()),
        "group_read_max_ms": float(1e3 * reads.max()),
        "group_read_median_ms": float(1e3 * np.median(reads)),
        "period_median_ms": float(1e3 * np.median(timing["period_s"]))
        if timing["period_s"]
        else None,
    }
    metrics["torque_off_at_end"] = result["torque_off"]
    error = result["error"]
    if isinstance(error, HardwareLimitError):
        metrics["tripped"] = str(error)
    if isinstance(error, KeyboardInterrupt):
        metrics["interrupted"] = f"while {result['state']}"
    (stage / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
    if rows:
        np.savez_compressed(stage / "log.npz", **log)
    if len(rows) > 1:
        figure = _figure(scenario, config, log)
        stamp(figure, f"hw {scenario}", config)
        figure.savefig(stage / f"{_STEMS[scenario]}.png", dpi=110, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(figure)
    try:
        from ..runner.report import write_report

        write_report([stage], titles=[title])
    except Exception as err:  # the results are written: say what failed
        metrics["warnings"] = [f"report.html not written: {err}"]
        (stage / "metrics.json").write_text(json.dumps(_jsonable(metrics), indent=2) + "\n")
    return metrics


_STEMS = {"bench-fixed": "fixed_reference", "bench-sine": "sine",
          "bench-sine-disturbed": "sine_disturbed"}  # fmt: skip


def _planned_pushes(config: Config):
    from ..scenarios.bench import _pushes

    return _pushes(config)


def _metrics(scenario: str, config: Config, log: dict) -> dict:
    """The simulation's metrics of ``scenario`` where a bench can measure them (no force sensor:
    the pushes are the planned ones)."""
    from ..scenarios.bench import (
        RECOVERY_BAND_DEG,
        first_time_within,
        fixed_push_metrics,
        phase_lag_deg,
        switch_count,
    )

    j = JOINT
    t = log["time_s"]
    tau0 = config.springs[j].tau0_nm
    out = {"joint": j, "tau0_nm": tau0, "switch_count": switch_count(log[f"{j}.mode"]),
           "max_abs_tau_interaction_nm": float(np.abs(log[f"{j}.tau_interaction_nm"]).max()),
           "peak_spring_deflection_deg":
               float(np.degrees(np.abs(log[f"{j}.spring_rad"]).max()))}  # fmt: skip
    p = config.scenario
    arm = log[f"{j}.arm_rad"]
    if scenario == "bench-fixed":
        reference = math.radians(p.reference_deg)
        lever = 0.15  # the bench tip (urdf/sea_bench.urdf)
        ks = config.springs[j].ks_nm_per_deg * 180.0 / math.pi
        pushes = _planned_pushes(config)
        out.update(fixed_push_metrics(log, j, reference, pushes, lever, tau0, ks))
        out["push_kind"] = p.push_kind
        return out
    ref = log[f"{j}.reference_rad"]
    ref_mod = log[f"{j}.reference_modified_rad"]
    tracked = t >= p.skip_s
    if scenario == "bench-sine":
        from ..catalogue.dynamixel import DYNAMIXEL
        from ..scenarios.bench import _sine

        servo = config.servos[j]
        omega = _sine(p, DYNAMIXEL[servo.model].at_supply(servo.supply_v)[1], j)[1]
        out["tracking_rms_deg"] = float(np.degrees(np.sqrt(np.mean((arm - ref)[tracked] ** 2))))
        out["phase_lag_deg"] = phase_lag_deg(t[tracked], ref[tracked], arm[tracked], omega)
        return out
    last_end = max(q.end_s for q in _planned_pushes(config))
    shift_deg = np.degrees(ref_mod - ref)
    out.update({
        "ref_mod_max_deg": float(np.degrees(ref_mod.max())),
        "reconverge_time_s": first_time_within(t, shift_deg, last_end, RECOVERY_BAND_DEG),
        "max_reference_shift_deg": float(np.abs(shift_deg).max()),
        "tracking_rms_deg": float(np.degrees(np.sqrt(np.mean((arm - ref_mod)[tracked] ** 2)))),
    })  # fmt: skip
    return out


def _figure(scenario: str, config: Config, log: dict):
    from ..scenarios.bench import _figure_fixed, _figure_sine

    tau0 = None if config.controller.mode == "rigid" else config.springs[JOINT].tau0_nm
    if scenario == "bench-fixed":
        return _figure_fixed(log, JOINT, math.radians(config.scenario.reference_deg), tau0)
    upper = math.radians(210.0)
    ref_mod = log[f"{JOINT}.reference_modified_rad"] if scenario == "bench-sine-disturbed" else None
    return _figure_sine(log, JOINT, ref_mod, tau0, upper)
