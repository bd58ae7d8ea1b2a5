"""Safety peaks are taken every physics step; metrics do not depend on the log rate."""

from __future__ import annotations

import math

import pybullet as pb
import pytest

from sea_arm.config import LogConfig, PhysicsConfig
from sea_arm.errors import ConfigError
from sea_arm.runner import build_config, run_scenario
from sea_arm.world.simulation import AxisTorque, Recorder, Simulation

from .conftest import config_for

PEAK_TOL = 0.02  # relative, per-step tracked peak vs the per-step truth
LOG_RATE_TOL = 0.005  # relative, a metric at log.rate_hz=1000 vs 100
IMPACT_NM, IMPACT_START_S, IMPACT_S = 1.0, 0.503, 0.004  # between two 10 ms log rows


def _numbers(metrics: dict, prefix: str = ""):
    for key, value in metrics.items():
        if key == "wall_time_s":
            continue
        if isinstance(value, dict):
            yield from _numbers(value, f"{prefix}{key}.")
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            yield f"{prefix}{key}", float(value)


@pytest.mark.parametrize("scenario", ["bench-fixed", "handshake-tug"])
def test_metrics_do_not_depend_on_the_log_rate(tmp_path, scenario):
    runs = {}
    for rate in (100, 1000):
        config = build_config(scenario, sets=[f"log.rate_hz={rate}"])
        runs[rate] = dict(_numbers(run_scenario(scenario, config, tmp_path / str(rate),
                                                replay=False)))  # fmt: skip
    assert runs[100].keys() == runs[1000].keys()
    for key, slow in runs[100].items():
        fast = runs[1000][key]
        if math.isnan(slow):
            assert math.isnan(fast), key
        else:
            assert fast == pytest.approx(slow, rel=LOG_RATE_TOL, abs=1e-9), key


def test_an_impact_between_log_rows_reports_its_per_step_peak():
    config = config_for("bench", physics=PhysicsConfig(gravity_m_per_s2=9.81))
    with Simulation(config) as sim:
        robot = sim.robot
        sim.reset({"bench": math.radians(30)})
        end = IMPACT_START_S + IMPACT_S
        sim.loads.append(AxisTorque("bench_spring", lambda t: IMPACT_NM if
                                    IMPACT_START_S <= t < end else 0.0))  # fmt: skip
        spring = robot.springs["bench"]
        index = robot.joint_map.joint_index["bench_spring"]
        recorder = Recorder()
        truth = 0.0
        for _ in range(round(1.0 / sim.dt)):
            sim.step({}, None, recorder)
            # the spring's torque on the output from PyBullet's state, as the next step applies it
            position, velocity = pb.getJointState(sim.body_id, index,
                                                  physicsClientId=sim.client_id)[:2]  # fmt: skip
            truth = max(truth, abs(spring.stiffness_nm_per_rad * position
                                   + spring.damping_nm_s_per_rad * velocity))  # fmt: skip
        tracked = robot.step_peaks()["peak_spring_torque_nm"]["bench"]
        logged = max(abs(v) for v in recorder.arrays()["bench.spring_torque_nm"])
    assert tracked == pytest.approx(truth, rel=PEAK_TOL)
    assert logged < (1.0 - PEAK_TOL) * truth  # the 100 Hz log alone would under-read


def test_log_rate_must_divide_the_physics_rate_and_hold_controller_rows():
    with pytest.raises(ConfigError, match="log.rate_hz"):
        config_for("bench", log=LogConfig(rate_hz=300.0))
    with pytest.raises(ConfigError, match="log.rate_hz"):
        config_for("bench", log=LogConfig(rate_hz=50.0))


def test_folded_saturation_runs_match_a_step_by_step_count():
    """The longest run at the Torque Limit cap, reduced from the logged steps in folds of any
    length, equals counting step by step (runs crossing a fold included)."""
    import numpy as np

    with Simulation(build_config("bench-fixed")) as sim:
        robot = sim.robot
        tracker = robot.peaks
        (_, k, cap), slots = tracker.servos[0], tracker.torque_count
        rng = np.random.default_rng(3)
        for trial in range(20):
            robot.reset_peaks()
            capped = rng.random(300) < rng.uniform(0.2, 0.95)
            signs = rng.choice([-1.0, 1.0], 300)
            forces = np.where(capped, signs * cap, signs * cap * rng.uniform(0, 0.99, 300))
            run = longest = 0
            cuts = sorted(rng.choice(np.arange(1, 300), 6, replace=False))
            for step, force in enumerate(forces):
                row = [0.0] * slots
                row[k] = float(force)
                tracker.forces.extend(row)
                tracker.deflections.extend([0.0] * len(tracker.springs))
                if step in cuts:
                    tracker.fold()
                run = run + 1 if abs(force) >= cap else 0
                longest = max(longest, run)
            peaks = robot.step_peaks()
            assert peaks["longest_saturation_s"][robot.driven[0]] == pytest.approx(
                longest * robot.dt_physics
            ), trial
            assert peaks["peak_servo_torque_nm"][robot.driven[0]] == np.abs(forces).max()


def test_a_nan_step_leaves_the_peaks_as_they_were():
    """A diverged step (NaN torques; the log's any_nan flags it) does not turn the peaks NaN."""
    import numpy as np

    with Simulation(build_config("bench-fixed")) as sim:
        robot = sim.robot
        slots, springs = robot.peaks.torque_count, len(robot.peaks.springs)
        robot.reset_peaks()
        robot.peaks.forces.extend([0.5] * slots + [math.nan] * slots)
        robot.peaks.deflections.extend([0.01] * springs + [math.nan] * springs)
        peaks = robot.step_peaks()
        values = [v for table in peaks.values() for v in table.values()]
        assert all(np.isfinite(values)), peaks
        assert peaks["peak_servo_torque_nm"][robot.driven[0]] == 0.5
