"""The paper's characterisation experiments on the test rig (servo + spring + 0.05 m flywheel).

- ``bench-load-test`` (section 3.1): 50 g masses added at 0.05 m until the servo can no longer hold
  (spring locked: the servo alone, as before the spring was designed) -> ``tmax_nm`` and, by eq. 1,
  ``kd_nm_per_deg``.
- ``bench-stiffness`` (section 4.1, Fig. 5): the motor holds its position, 50 g steps across the
  10 deg design range, the deflection read through the 0.3 deg spring encoder, a least-squares
  torque-deflection line -> ``ks_fit_nm_per_deg``, ``r2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..catalogue.paper import eq1_stiffness_nm_per_deg
from ..config.schema import Config, _check
from ..world.simulation import AxisTorque, Recorder, Simulation
from . import Scenario, ScenarioResult, register
from .subject import held_joint_motion, static_defaults, subject_of

MASS_KG = 0.050  # one mass (paper, sections 3.1 and 4.1)
FLYWHEEL_RADIUS_M = 0.05  # load radius (paper)


@dataclass(frozen=True)
class LoadTestParams:
    mass_g: float = 50.0
    radius_m: float = FLYWHEEL_RADIUS_M
    step_s: float = 1.5  # time between two masses [s]
    settle_s: float = 0.3  # after adding a mass, before watching for a yield [s]
    yield_deg: float = 2.0  # the output drifting this much after settling is a yield
    max_masses: int = 200  # 4.9 N m: past every servo's maximum torque

    def __post_init__(self):
        for name in ("mass_g", "radius_m", "step_s", "yield_deg"):
            _check(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")
        _check(0 < self.settle_s < self.step_s, "settle_s", self.settle_s, "in (0, step_s)")
        _check(self.max_masses >= 1, "max_masses", self.max_masses, "an integer >= 1")

    @property
    def torque_per_mass_nm(self) -> float:
        return self.mass_g / 1000.0 * 9.81 * self.radius_m


def _mass_count_loader(params, count_at, spring_joint: str):
    """The flywheel's masses: a known torque about ``spring_joint``'s axis on its output."""
    per_mass = params.torque_per_mass_nm
    return AxisTorque(spring_joint, lambda t: per_mass * count_at(t), params.radius_m)


def run_load_test(config: Config, progress=None) -> ScenarioResult:
    p: LoadTestParams = config.scenario
    subject = subject_of(config)
    j = subject.joint
    held = 0
    yielded = False
    with Simulation(config, subject.held) as sim:
        sim.reset(subject.pose(0.0))
        masses = {"n": 0}
        sim.loads.append(_mass_count_loader(p, lambda t: masses["n"], subject.spring))
        recorder = Recorder()
        for n in range(1, p.max_masses + 1):
            masses["n"] = n
            sim.run(p.settle_s, None, recorder)
            after_settle = sim.robot.arm_angles()[j]
            sim.run(p.step_s - p.settle_s, None, recorder)
            drift = abs(sim.robot.arm_angles()[j] - after_settle)
            if progress is not None:
                progress(n / p.max_masses)
            if drift > math.radians(p.yield_deg):
                yielded = True
                break
            held = n
    tmax = held * p.torque_per_mass_nm
    metrics = {
        "joint": j,
        "servo": config.servos[j].model,
        "servo_max_torque_nm": config.servos[j].max_torque_nm,
        "masses_held": held,
        "yielded": yielded,
        "torque_per_mass_nm": p.torque_per_mass_nm,
        "tmax_nm": tmax,
        "kd_nm_per_deg": eq1_stiffness_nm_per_deg(tmax),
        "paper_tmax_nm": 0.64 / 0.7,
        "paper_kd_nm_per_deg": 0.064,
    }
    log = recorder.controller_arrays()
    full_log = recorder.arrays()
    metrics.update(held_joint_motion(log, subject))
    return ScenarioResult(metrics, full_log, {"load_test": _figure_load_test(log, p, held, j)})


@dataclass(frozen=True)
class StiffnessParams:
    mass_g: float = 50.0
    radius_m: float = FLYWHEEL_RADIUS_M
    step_s: float = 1.0  # time per load step; the reading is taken at its end [s]
    range_deg: float = 10.0  # load up to the torque that deflects the model spring this much

    def __post_init__(self):
        for name in ("mass_g", "radius_m", "step_s", "range_deg"):
            _check(getattr(self, name) > 0, name, getattr(self, name), "must be > 0")

    @property
    def torque_per_mass_nm(self) -> float:
        return self.mass_g / 1000.0 * 9.81 * self.radius_m


def fit_line(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """Least-squares ``y = slope x + intercept`` and its coefficient of determination."""
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    r2 = 1.0 - float(residual @ residual) / float(((y - y.mean()) ** 2).sum())
    return float(slope), float(intercept), r2


def run_stiffness(config: Config, progress=None) -> ScenarioResult:
    p: StiffnessParams = config.scenario
    subject = subject_of(config)
    j = subject.joint
    ks_model = config.springs[j].ks_nm_per_deg
    steps = int(ks_model * p.range_deg / p.torque_per_mass_nm + 1e-9)
    torques, deflections = [0.0], []
    with Simulation(config, subject.held) as sim:
        sim.reset(subject.pose(0.0))
        masses = {"n": 0}
        sim.loads.append(_mass_count_loader(p, lambda t: masses["n"], subject.spring))
        recorder = Recorder()
        sim.run(p.step_s, None, recorder)
        deflections.append(sim.robot.last_readings[j].spring_rad)
        for n in range(1, steps + 1):
            masses["n"] = n
            sim.run(p.step_s, None, recorder)
            torques.append(n * p.torque_per_mass_nm)
            deflections.append(sim.robot.last_readings[j].spring_rad)  # encoder reading
            if progress is not None:
                progress(n / steps)
    deflection_deg = np.degrees(deflections)
    torque = np.asarray(torques)
    slope, intercept, r2 = fit_line(deflection_deg, torque)
    metrics = {
        "joint": j,
        "ks_fit_nm_per_deg": slope,
        "ks_model_nm_per_deg": ks_model,
        "fit_error_percent": 100.0 * (slope - ks_model) / ks_model,
        "intercept_nm": intercept,
        "r2": r2,
        "steps": steps,
        "encoder_resolution_deg": config.sensors.encoder_resolution_deg,
        "points": {"torque_nm": torque.tolist(), "deflection_deg": deflection_deg.tolist()},
        "paper_ks_nm_per_deg": 0.066,
        "paper_ksim_nm_per_deg": 0.0656,
    }
    figure = _figure_stiffness(deflection_deg, torque, slope, intercept, r2, ks_model)
    log = recorder.controller_arrays()
    full_log = recorder.arrays()
    metrics.update(held_joint_motion(log, subject))
    return ScenarioResult(metrics, full_log, {"stiffness": figure})


def _figure_load_test(log, p: LoadTestParams, held: int, j: str):
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    t = log["time_s"]
    ax1.plot(t, np.degrees(log[f"{j}.arm_rad"]), label="output angle")
    ax1.set_ylabel("angle [deg]")
    ax1.legend(loc="upper left")
    ax2.plot(t, -log[f"{j}.servo_torque_nm"], label="servo torque against the load")
    ax2.axhline(held * p.torque_per_mass_nm, color="k", ls="--", lw=0.8,
                label=f"T_max = {held} masses = {held * p.torque_per_mass_nm:.3f} N m")  # fmt: skip
    ax2.set_xlabel("time [s]")
    ax2.set_ylabel("torque [N m]")
    ax2.legend(loc="upper left")
    fig.suptitle("Load test (paper section 3.1): 50 g at 0.05 m per step")
    return fig


def _figure_stiffness(deflection_deg, torque, slope, intercept, r2, ks_model):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(deflection_deg, torque, "o", label="simulated encoder readings")
    x = np.linspace(0, max(deflection_deg.max(), 1e-3), 50)
    ax.plot(x, slope * x + intercept, "-", label=f"fit: Ks = {slope:.4f} N m/deg, R2 = {r2:.4f}")
    ax.plot(x, ks_model * x, ":", color="k", label=f"model: {ks_model:.4f} N m/deg")
    ax.plot(x, 0.066 * x, "--", color="gray", lw=0.8, label="paper, measured: 0.066 N m/deg")
    ax.set_xlabel("deflection [deg]")
    ax.set_ylabel("torque [N m]")
    ax.set_title("Spring stiffness (paper Fig. 5)")
    ax.legend()
    return fig


register(
    Scenario(
        name="bench-load-test",
        robot="rig",
        summary="paper 3.1: add 50 g at 0.05 m until the MX-28 yields -> T_max, Kd (eq. 1)",
        params_type=LoadTestParams,
        run=run_load_test,
        defaults={"controller": {"mode": "rigid"}},
        single_joint_defaults=static_defaults,
    )
)
register(
    Scenario(
        name="bench-stiffness",
        robot="rig",
        summary="paper 4.1 / Fig. 5: 50 g steps, 0.3 deg encoder, least-squares Ks and R2",
        params_type=StiffnessParams,
        run=run_stiffness,
        defaults={"controller": {"mode": "sea-pid"}},
        single_joint_defaults=static_defaults,
    )
)
