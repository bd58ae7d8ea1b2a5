"""The paper's controller experiments on the 1-DOF bench (section 4.2, Figs. 6-8).

- ``bench-fixed`` (Fig. 6): a constant reference; pushes at the tip in both directions, some
  below and some above the threshold.
- ``bench-sine`` (Fig. 7): a sinusoidal reference at the servo's top speed, nobody touching.
- ``bench-sine-disturbed`` (Fig. 8): the same with a push above the threshold near the top of the
  sine; the modified reference stays below the 210 deg limit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..config.schema import Config, _check
from ..control.trajectory import minimum_jerk
from ..io.figures import legend_beside, shade_compensation
from ..world.disturbance import PUSH_KINDS, TipPush, pushes_from_lists
from ..world.simulation import Recorder, Simulation
from . import Scenario, ScenarioResult, register
from .subject import (
    fixed_defaults,
    held_joint_motion,
    sine_defaults,
    sine_disturbed_defaults,
    subject_of,
)

RECOVERY_BAND_DEG = 1.0  # "back at the reference" (issue: within 1 deg)
PUSH_SETTLE_S = 0.3  # after a push ends, its passive deflection is still decaying [s]


def _progress_runner(sim, duration_s, reference, recorder, progress, chunks=20):
    done = 0.0
    for k in range(chunks):
        span = duration_s * (k + 1) / chunks - done
        sim.run(span, reference, recorder)
        done += span
        if progress is not None:
            progress(done / duration_s)


def switch_count(mode: np.ndarray) -> int:
    """Number of nominal -> compensation transitions in a 0/1 mode log."""
    mode = mode.astype(bool)
    return int(np.count_nonzero(mode[1:] & ~mode[:-1]) + (1 if mode[:1].any() else 0))


def first_time_within(t, error_deg, t_from, band_deg) -> float | None:
    """Time after ``t_from`` until ``|error|`` enters ``band_deg`` for good (None: never)."""
    after = t >= t_from
    outside = after & (np.abs(error_deg) > band_deg)
    if not after.any():
        return None
    if not outside.any():
        return 0.0
    last_outside = np.nonzero(outside)[0][-1]
    if last_outside + 1 >= len(t):
        return None
    return float(t[last_outside + 1] - t_from)


class _PushLists:
    def check_whole(self) -> None:
        """Checks across keys, once every layer of the configuration is in (build_config)."""
        _check_pushes(self)


@dataclass(frozen=True)
class FixedParams(_PushLists):
    reference_deg: float = 90.0  # arm horizontal: the largest gravity load on the spring
    duration_s: float = 12.0
    # Pushes at the 0.15 m tip: +-0.6 N is 0.09 N m (below tau0 = 0.2 N m), +-2.5 N is 0.375 N m.
    push_start_s: tuple[float, ...] = (1.0, 3.0, 5.0, 8.0)
    push_rise_s: tuple[float, ...] = (0.2, 0.2, 0.2, 0.2)
    push_hold_s: tuple[float, ...] = (0.8, 0.8, 0.8, 0.8)
    push_release_s: tuple[float, ...] = (0.2, 0.2, 0.2, 0.2)
    push_force_n: tuple[float, ...] = (0.6, -0.6, 2.5, -2.5)
    timing_jitter_s: float = 0.0  # seeded uniform jitter of each push's start [s]
    force_jitter_fraction: float = 0.0  # seeded uniform relative jitter of each push's force
    # "force": each push is a force source (it cannot be yielded from); "hand": a person's hand
    # pushing through its impedance (a rigid arm feels the push profile, a yielding one less)
    push_kind: str = "force"
    push_stiffness_n_per_m: float = 400.0  # the hand's endpoint stiffness (200-1000 N/m)
    push_damping_n_s_per_m: float = 15.0  # and damping (5-30 N s/m)

    def __post_init__(self):
        _check(self.duration_s > 0, "duration_s", self.duration_s, "must be > 0")
        _check(self.timing_jitter_s >= 0, "timing_jitter_s", self.timing_jitter_s, "must be >= 0")
        _check(0 <= self.force_jitter_fraction < 1, "force_jitter_fraction",
               self.force_jitter_fraction, "in [0, 1)")  # fmt: skip
        _check_push_kind(self)


def _check_pushes(p) -> None:
    """Push lists of one length, every push inside the run (a push after the end is refused,
    not dropped)."""
    n = len(p.push_start_s)
    for name in ("push_rise_s", "push_hold_s", "push_release_s", "push_force_n"):
        _check(len(getattr(p, name)) == n, name, list(getattr(p, name)),
               f"a list as long as push_start_s ({n})")  # fmt: skip
    for k, start in enumerate(p.push_start_s):
        end = start + p.push_rise_s[k] + p.push_hold_s[k] + p.push_release_s[k]
        _check(end + p.timing_jitter_s <= p.duration_s, "push_start_s", list(p.push_start_s),
               f"pushes that end within duration_s = {p.duration_s} s (push {k + 1} ends at "
               f"{end + p.timing_jitter_s:g} s with its jitter)")  # fmt: skip


def _check_push_kind(p) -> None:
    _check(p.push_kind in PUSH_KINDS, "push_kind", p.push_kind, "force or hand")
    _check(100.0 <= p.push_stiffness_n_per_m <= 3000.0, "push_stiffness_n_per_m",
           p.push_stiffness_n_per_m, "within the physical range 100-3000 N/m")  # fmt: skip
    _check(1.0 <= p.push_damping_n_s_per_m <= 80.0, "push_damping_n_s_per_m",
           p.push_damping_n_s_per_m, "within the physical range 1-80 N s/m")  # fmt: skip


@dataclass(frozen=True)
class SineParams:
    center_deg: float = 120.0
    amplitude_deg: float = 45.0
    # The servo's "maximum speed" of Fig. 7: the peak reference speed is this fraction of the
    # servo's no-load speed; the frequency follows from it.
    speed_fraction: float = 0.8
    duration_s: float = 6.0
    # the amplitude fades in over the first skip_s, which the tracking metrics leave out [s]
    skip_s: float = 1.0

    def __post_init__(self):
        _check(self.amplitude_deg > 0, "amplitude_deg", self.amplitude_deg, "must be > 0")
        _check(0 < self.speed_fraction <= 1, "speed_fraction", self.speed_fraction, "in (0, 1]")
        _check(self.duration_s > self.skip_s >= 0, "duration_s", self.duration_s, "> skip_s >= 0")


@dataclass(frozen=True)
class SineDisturbedParams(SineParams, _PushLists):
    center_deg: float = 150.0
    amplitude_deg: float = 45.0  # tops out at 195 deg, 15 deg under the 210 deg limit
    duration_s: float = 8.0
    # An upward push of 3 N at the tip (0.45 N m) near the top of the second cycle.
    push_start_s: tuple[float, ...] = (2.0,)
    push_rise_s: tuple[float, ...] = (0.15,)
    push_hold_s: tuple[float, ...] = (1.0,)
    push_release_s: tuple[float, ...] = (0.15,)
    push_force_n: tuple[float, ...] = (3.0,)
    timing_jitter_s: float = 0.0
    force_jitter_fraction: float = 0.0
    # "force": each push is a force source (it cannot be yielded from); "hand": a person's hand
    # pushing through its impedance (a rigid arm feels the push profile, a yielding one less)
    push_kind: str = "force"
    push_stiffness_n_per_m: float = 400.0  # the hand's endpoint stiffness (200-1000 N/m)
    push_damping_n_s_per_m: float = 15.0  # and damping (5-30 N s/m)

    def __post_init__(self):
        super().__post_init__()
        _check_push_kind(self)


def _pushes(config: Config):
    p = config.scenario
    rng = np.random.default_rng(config.seed)
    return pushes_from_lists("scenario", p.push_start_s, p.push_rise_s, p.push_hold_s,
                             p.push_release_s, p.push_force_n, rng, p.timing_jitter_s,
                             p.force_jitter_fraction)  # fmt: skip


END_OF_HOLD_MARGIN_S = 0.02  # "end of the hold": this long before the release starts [s]


def _tip_push(subject, pushes, p) -> TipPush:
    return TipPush(subject.tip, subject.spring, pushes, p.push_kind, p.push_stiffness_n_per_m,
                   p.push_damping_n_s_per_m, subject.joint)  # fmt: skip


def _transmitted(log: dict, j: str, pushes, lever_m: float) -> dict:
    """Per push, the torque the push transmits [N m] when the controller switches into
    compensation and at the end of the push's hold (None: it did not switch)."""
    t, mode = log["time_s"], log[f"{j}.mode"].astype(bool)
    applied = log.get("push_applied_force_n", np.zeros_like(t)) * lever_m
    at_switch, at_end = [], []
    for q in pushes:
        inside = (t >= q.start_s) & (t < q.end_s) & mode
        if not inside.any():
            at_switch.append(None)
            at_end.append(None)
            continue
        k = int(np.flatnonzero(inside)[0])
        hold_end = q.start_s + q.rise_s + q.hold_s - END_OF_HOLD_MARGIN_S
        end = min(int(np.searchsorted(t, hold_end)), len(t) - 1)
        at_switch.append(float(applied[min(k + 1, len(t) - 1)]))
        at_end.append(float(applied[end]))
    return {"transmitted_torque_at_switch_nm": at_switch,
            "transmitted_torque_end_of_hold_nm": at_end}  # fmt: skip


def _lever_m(sim: Simulation, subject) -> float:
    """Distance from the subject's axis to the push point, at the reset configuration [m]."""
    q = sim.robot.q_true()
    child = sim.model.model.frames[sim.model.model.getFrameId(subject.spring)].name
    axis = sim.model.frame_position(q, child)
    return float(np.linalg.norm(sim.model.frame_position(q, subject.tip) - axis))


def run_fixed(config: Config, progress=None) -> ScenarioResult:
    p: FixedParams = config.scenario
    subject = subject_of(config)
    j = subject.joint
    pushes = _pushes(config)
    tau0 = config.springs[j].tau0_nm
    reference = math.radians(p.reference_deg)
    with Simulation(config, subject.held) as sim:
        sim.reset(subject.pose(reference))
        lever = _lever_m(sim, subject)
        load = _tip_push(subject, pushes, p)
        sim.loads.append(load)
        recorder = Recorder()
        _progress_runner(sim, p.duration_s, lambda t: ({j: reference}, {}), recorder, progress)
        ks = sim.robot.springs[j].stiffness_nm_per_rad
        peaks = sim.robot.step_peaks()
    log = recorder.controller_arrays()
    full_log = recorder.arrays()
    log["push_force_n"] = np.array([load.force_now(t) for t in log["time_s"]])
    full_log["push_force_n"] = np.array([load.force_now(x) for x in full_log["time_s"]])
    metrics = {
        "tau0_nm": tau0,
        "switch_count": switch_count(log[f"{j}.mode"]),
        "max_abs_tau_interaction_nm": float(np.abs(log[f"{j}.tau_interaction_nm"]).max()),
        **fixed_push_metrics(log, j, reference, pushes, lever, tau0, ks),
        "push_kind": p.push_kind,
        **_transmitted(log, j, pushes, lever),
    }
    metrics["joint"] = j
    metrics.update({key: values.get(j) for key, values in peaks.items()})
    metrics.update(held_joint_motion(log, subject))
    figure = _figure_fixed(log, j, reference, None if config.controller.mode == "rigid" else tau0)
    return ScenarioResult(metrics, full_log, {"fixed_reference": figure})


def fixed_push_metrics(log, j: str, reference: float, pushes, lever: float, tau0: float,
                       ks: float) -> dict:  # fmt: skip
    """The fixed-reference experiment's metrics of a log (simulated or recorded on the servos):
    deviations and reference shifts overall and during the pushes below the threshold (with
    ``PUSH_SETTLE_S`` after each), their passive deflection, the recovery after the last push.
    ``lever``: tip distance [m]; ``ks``: the spring's stiffness [N m/rad]."""
    t = log["time_s"]
    error_deg = np.degrees(log[f"{j}.arm_rad"] - reference)
    ref_shift_deg = np.degrees(log[f"{j}.reference_modified_rad"] - reference)
    sub = [q for q in pushes if abs(q.force_n) * lever <= tau0]
    sub_window = np.zeros_like(t, dtype=bool)
    for q in sub:
        sub_window |= (t >= q.start_s) & (t < q.end_s + PUSH_SETTLE_S)
    last_end = max((q.end_s for q in pushes), default=0.0)
    return {
        "max_deviation_deg": float(np.abs(error_deg).max()),
        "deviation_below_threshold_deg": float(np.abs(error_deg[sub_window]).max())
        if sub_window.any()
        else 0.0,
        "passive_deflection_deg": max((abs(q.force_n) * lever / ks for q in sub), default=0.0)
        * 180.0
        / math.pi,
        "spring_change_below_threshold_deg": _spring_change(log, j, sub, t),
        "reference_shift_below_threshold_deg": float(np.abs(ref_shift_deg[sub_window]).max())
        if sub_window.any()
        else 0.0,
        "recovery_time_s": first_time_within(t, error_deg, last_end, RECOVERY_BAND_DEG),
        "push_torque_nm": [q.force_n * lever for q in pushes],
    }


def _spring_change(log, j: str, pushes, t) -> float:
    """Largest measured change of the spring deflection during the given pushes, from its value
    when each push starts [deg]."""
    spring = log[f"{j}.spring_rad"]
    change = 0.0
    for push in pushes:
        window = (t >= push.start_s) & (t < push.end_s + PUSH_SETTLE_S)
        if window.any():
            start = spring[np.argmax(t >= push.start_s)]
            change = max(change, float(np.degrees(np.abs(spring[window] - start).max())))
    return change


def _sine(p: SineParams, no_load_speed: float, j: str):
    amplitude = math.radians(p.amplitude_deg)
    omega = p.speed_fraction * no_load_speed / amplitude
    center = math.radians(p.center_deg)

    def reference(t: float):
        # the amplitude fades in over skip_s (minimum jerk): no velocity step at t = 0
        envelope, envelope_rate = minimum_jerk(t / p.skip_s) if p.skip_s > 0 else (1.0, 0.0)
        envelope_rate = envelope_rate / p.skip_s if p.skip_s > 0 else 0.0
        sine, cosine = math.sin(omega * t), math.cos(omega * t)
        angle = center + amplitude * envelope * sine
        rate = amplitude * (envelope * omega * cosine + envelope_rate * sine)
        return {j: angle}, {j: rate}

    # fmt: skip

    return reference, omega


def phase_lag_deg(t, reference, response, omega) -> float:
    """Phase of ``response`` behind ``reference`` at ``omega`` [rad/s], by least squares [deg]."""
    basis = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    (a_r, b_r, _), *_ = np.linalg.lstsq(basis, reference, rcond=None)
    (a_y, b_y, _), *_ = np.linalg.lstsq(basis, response, rcond=None)
    lag = math.atan2(b_r, a_r) - math.atan2(b_y, a_y)
    return math.degrees((lag + math.pi) % (2 * math.pi) - math.pi)


def run_sine(config: Config, progress=None) -> ScenarioResult:
    p: SineParams = config.scenario
    subject = subject_of(config)
    j = subject.joint
    disturbed = isinstance(p, SineDisturbedParams)
    with Simulation(config, subject.held) as sim:
        servo = sim.robot.servos[j]
        reference, omega = _sine(p, servo.no_load_speed_rad_s, j)
        _check(
            servo.lower_rad <= math.radians(p.center_deg - p.amplitude_deg)
            and math.radians(p.center_deg + p.amplitude_deg) <= servo.upper_rad,
            "scenario.center_deg", p.center_deg,
            f"a sine of +-{p.amplitude_deg} deg inside {j}'s limits "
            f"[{math.degrees(servo.lower_rad):.0f}, {math.degrees(servo.upper_rad):.0f}] deg",
        )  # fmt: skip
        sim.reset(subject.pose(reference(0.0)[0][j]))
        load = None
        if disturbed:
            load = _tip_push(subject, _pushes(config), p)
            sim.loads.append(load)
        recorder = Recorder()
        _progress_runner(sim, p.duration_s, reference, recorder, progress)
        upper = servo.upper_rad
        peaks = sim.robot.step_peaks()
    log = recorder.controller_arrays()
    full_log = recorder.arrays()
    t = log["time_s"]
    ref = log[f"{j}.reference_rad"]
    ref_mod = log[f"{j}.reference_modified_rad"]
    arm = log[f"{j}.arm_rad"]
    tracked = t >= p.skip_s
    metrics = {
        "frequency_hz": omega / (2 * math.pi),
        "peak_reference_speed_deg_s": math.degrees(omega * math.radians(p.amplitude_deg)),
        "switch_count": switch_count(log[f"{j}.mode"]),
        "max_abs_tau_interaction_nm": float(np.abs(log[f"{j}.tau_interaction_nm"]).max()),
        "joint": j,
        **{key: values.get(j) for key, values in peaks.items()},
        **held_joint_motion(log, subject),
    }
    tau0 = None if config.controller.mode == "rigid" else config.springs[j].tau0_nm
    if not disturbed:
        metrics["tracking_rms_deg"] = float(np.degrees(np.sqrt(np.mean((arm - ref)[tracked] ** 2))))
        metrics["phase_lag_deg"] = phase_lag_deg(t[tracked], ref[tracked], arm[tracked], omega)
        figure = _figure_sine(log, j, None, tau0, upper)
    else:
        log["push_force_n"] = np.array([load.force_now(x) for x in t])
        full_log["push_force_n"] = np.array([load.force_now(x) for x in full_log["time_s"]])
        last_end = max(q.end_s for q in load.pushes)
        shift_deg = np.degrees(ref_mod - ref)
        metrics.update(
            {
                "ref_mod_max_deg": float(np.degrees(ref_mod.max())),
                "upper_limit_deg": math.degrees(upper),
                "reconverge_time_s": first_time_within(t, shift_deg, last_end, RECOVERY_BAND_DEG),
                "max_reference_shift_deg": float(np.abs(shift_deg).max()),
                "tracking_rms_deg": float(
                    np.degrees(np.sqrt(np.mean((arm - ref_mod)[tracked] ** 2)))
                ),
            }
        )
        figure = _figure_sine(log, j, ref_mod, tau0, upper)
    stem = "sine_disturbed" if disturbed else "sine"
    return ScenarioResult(metrics, full_log, {stem: figure})


def _shade_compensation(ax, t, mode):
    shade_compensation(ax, t, mode, label="torque compensation")


def _torque_panel(ax, log, j, tau0):
    """The estimate against +-tau0 (``tau0`` None: a rigid run, which has no estimate)."""
    t = log["time_s"]
    if tau0 is None:
        ax.text(0.5, 0.5, "rigid: the spring is locked, there is no interaction estimate",
                ha="center", va="center", transform=ax.transAxes, color="0.4")  # fmt: skip
        ax.set_xlabel("time [s]")
        ax.set_yticks([])
        return
    ax.plot(t, log[f"{j}.tau_interaction_nm"], label="interaction torque estimate")
    ax.axhline(tau0, color="k", ls="--", lw=0.8, label=f"+-tau0 = {tau0:g} N m")
    ax.axhline(-tau0, color="k", ls="--", lw=0.8)
    _shade_compensation(ax, t, log[f"{j}.mode"])
    ax.set_xlabel("time [s]")
    ax.set_ylabel("torque [N m]")
    legend_beside(ax)


def _figure_fixed(log, j, reference, tau0):
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    t = log["time_s"]
    ax1.plot(t, np.full_like(t, math.degrees(reference)), "k--", lw=0.8, label="reference")
    ax1.plot(t, np.degrees(log[f"{j}.reference_modified_rad"]), color="tab:orange",
             label="modified reference")  # fmt: skip
    ax1.plot(t, np.degrees(log[f"{j}.arm_rad"]), color="tab:green", label="arm angle")
    _shade_compensation(ax1, t, log[f"{j}.mode"])
    ax1.set_ylabel("angle [deg]")
    legend_beside(ax1)
    ax1.set_title("Fixed reference with pushes (paper Fig. 6); shaded: torque compensation")
    _torque_panel(ax2, log, j, tau0)
    return fig


def _figure_sine(log, j, ref_mod, tau0, upper):
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    t = log["time_s"]
    ax1.plot(t, np.degrees(log[f"{j}.reference_rad"]), color="tab:blue", label="reference")
    if ref_mod is not None:
        ax1.plot(t, np.degrees(ref_mod), color="tab:orange", label="modified reference")
        ax1.axhline(math.degrees(upper), color="k", lw=0.8, ls=":",
                    label="joint limit (bounds the modified reference)")  # fmt: skip
        ax1.set_title("Sine with a disturbance (paper Fig. 8); shaded: torque compensation")
    else:
        ax1.set_title("Sine tracking at the servo's top speed (paper Fig. 7)")
    ax1.plot(t, np.degrees(log[f"{j}.arm_rad"]), color="tab:green", label="arm angle")
    _shade_compensation(ax1, t, log[f"{j}.mode"])
    ax1.set_ylabel("angle [deg]")
    legend_beside(ax1)
    _torque_panel(ax2, log, j, tau0)
    return fig


SCENARIOS = (
    ("bench-fixed", "paper Fig. 6: fixed reference, pushes below and above tau0",
     FixedParams, run_fixed, fixed_defaults),
    ("bench-sine", "paper Fig. 7: sine at the servo's top speed, no disturbance",
     SineParams, run_sine, sine_defaults),
    ("bench-sine-disturbed", "paper Fig. 8: sine with a push above tau0; 210 deg limit",
     SineDisturbedParams, run_sine, sine_disturbed_defaults),
)  # fmt: skip
for name, summary, params, runner, single in SCENARIOS:
    register(Scenario(name, "bench", summary, params, runner, single_joint_defaults=single))


BENCH = "bench"


@dataclass(frozen=True)
class DampingParams:
    compare_damping_nm_s_per_rad: float = 0.0  # the spring damping to compare the default with
    hf_cutoff_hz: float = 5.0  # spring-deflection content above this is "high frequency" [Hz]

    def __post_init__(self):
        _check(self.compare_damping_nm_s_per_rad >= 0, "compare_damping_nm_s_per_rad",
               self.compare_damping_nm_s_per_rad, "must be >= 0")  # fmt: skip
        _check(self.hf_cutoff_hz > 0, "hf_cutoff_hz", self.hf_cutoff_hz, "must be > 0")


def high_frequency_fraction(t: np.ndarray, signal: np.ndarray, cutoff_hz: float) -> float:
    """RMS fraction of ``signal`` (mean removed) above ``cutoff_hz`` [-]."""
    spectrum = np.abs(np.fft.rfft(signal - signal.mean())) ** 2
    freq = np.fft.rfftfreq(len(signal), float(t[1] - t[0]))
    return float(np.sqrt(spectrum[freq > cutoff_hz].sum() / spectrum.sum()))


def threshold_crossings(tau: np.ndarray, tau0: float) -> int:
    """How often ``|tau|`` crosses ``tau0``, either way."""
    return int(np.count_nonzero(np.diff((np.abs(tau) > tau0).astype(int))))


def run_damping(config: Config, progress=None) -> ScenarioResult:
    """The paper's claim that TPU damping smooths mode switches, measured: Figs. 6 and 8 run with
    the configured spring damping and with ``compare_damping_nm_s_per_rad``."""
    import dataclasses

    p: DampingParams = config.scenario
    spring = config.springs[BENCH]
    tau0 = spring.tau0_nm
    cases = {}
    logs = {}
    runs = [
        (name, params)
        for name, params in (
            ("bench-fixed", FixedParams()),
            ("bench-sine-disturbed", SineDisturbedParams()),
        )
    ]
    dampings = {"default": spring.damping_nm_s_per_rad, "compare": p.compare_damping_nm_s_per_rad}
    total = len(runs) * len(dampings)
    done = 0
    for name, params in runs:
        runner = run_fixed if name == "bench-fixed" else run_sine
        for label, damping in dampings.items():
            springs = {BENCH: dataclasses.replace(spring, damping_nm_s_per_rad=damping)}
            result = runner(dataclasses.replace(config, springs=springs, scenario=params))
            log = result.log
            deflection = log[f"{BENCH}.spring_rad"]
            cases[f"{name}/{label}"] = {
                "damping_nm_s_per_rad": damping,
                "switch_count": result.metrics["switch_count"],
                "threshold_crossings": threshold_crossings(
                    log[f"{BENCH}.tau_interaction_nm"], tau0
                ),
                "hf_fraction": high_frequency_fraction(log["time_s"], deflection, p.hf_cutoff_hz),
            }
            logs[(name, label)] = log
            done += 1
            if progress is not None:
                progress(done / total)
            for figure in result.figures.values():
                import matplotlib.pyplot as plt

                plt.close(figure)
    ratios = {
        name: cases[f"{name}/compare"]["hf_fraction"] / cases[f"{name}/default"]["hf_fraction"]
        for name, _ in runs
    }
    metrics = {"cases": cases, "hf_fraction_ratio_compare_over_default": ratios}
    return ScenarioResult(metrics, {}, {"damping": _figure_damping(logs, dampings, tau0)})


def _figure_damping(logs, dampings, tau0):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(8, 5.5))
    for ax, name in zip(axes, ("bench-fixed", "bench-sine-disturbed"), strict=True):
        for label, damping in dampings.items():
            log = logs[(name, label)]
            ax.plot(log["time_s"], np.degrees(log[f"{BENCH}.spring_rad"]),
                    label=f"{label}: c = {damping} N m s/rad", lw=1.0)  # fmt: skip
        ax.set_ylabel("spring deflection [deg]")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("TPU damping across mode switches")
    fig.tight_layout()
    return fig


register(
    Scenario(
        name="bench-damping",
        robot="bench",
        summary="TPU damping claim: Figs. 6 and 8 with and without spring damping",
        params_type=DampingParams,
        run=run_damping,
    )
)
