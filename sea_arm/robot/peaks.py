"""Per-physics-step safety peaks: every step's actuator torques and spring deflections, reduced.

A safety peak never comes from a sampled log: the log is written once a controller period, and a
spring's torque or a servo at its cap can peak between two rows. :class:`StepPeaks` keeps what
:meth:`sea_arm.robot.SeaRobot.apply_actuators` computed at *every* physics step. Appending to two
flat ``array('d')`` buffers is all a step pays; every :data:`PEAK_FOLD_STEPS` steps (and whenever
the peaks are read or the world is saved) numpy folds the buffers into running extremes and into
each servo's runs at its Torque Limit cap, which tells a servo overload (a run longer than the
verdict allows) from a touch of the cap. A NaN step (a diverged world, which the log's
``any_nan`` flags) leaves the extremes as they were.
"""

from __future__ import annotations

import math
from array import array

import numpy as np

SATURATION_FRACTION = 0.999  # a servo torque this close to its Torque Limit cap is saturated
PEAK_FOLD_STEPS = 1024  # steps logged between two reductions of the per-step peaks


class StepPeaks:
    """Running extremes of one robot's per-step actuator torques and spring deflections.

    Args:
        torque_count: torques a step gives (the robot's torque joints, in its order).
        springs: ``(name, slot)`` of each spring joint: its torque's slot in a step's torques.
        servos: ``(name, slot, max_torque_nm)`` of each driven servo.
        dt_s: the physics step [s] (saturation runs are counted in steps).

    Each physics step extends :attr:`forces` by its ``torque_count`` torques and
    :attr:`deflections` by one deflection per spring, then calls :meth:`fold` once
    ``len(forces) >= fold_at``.
    """

    def __init__(
        self,
        torque_count: int,
        springs: list[tuple[str, int]],
        servos: list[tuple[str, int, float]],
        dt_s: float,
    ):
        self.torque_count = torque_count
        self.springs = list(springs)
        self.servos = [(name, k, SATURATION_FRACTION * cap) for name, k, cap in servos]
        self.dt_s = dt_s
        self.fold_at = PEAK_FOLD_STEPS * torque_count
        self.reset()

    def reset(self) -> None:
        """Start afresh (a robot's reset)."""
        self.force_max, self.force_min = np.zeros(self.torque_count), np.zeros(self.torque_count)
        self.spring_max, self.spring_min = np.zeros(len(self.springs)), np.zeros(len(self.springs))
        self.saturated_steps = [0] * len(self.servos)  # the run at the cap so far
        self.saturated_longest = [0] * len(self.servos)
        # every step's torques, one step after the other, and spring deflections, since the
        # last fold
        self.forces = array("d")
        self.deflections = array("d")

    def fold(self) -> None:
        """Reduce the logged steps into the running extremes and saturation runs."""
        if not self.forces:
            return
        # fmax/fmin: a NaN step leaves the extremes as they were
        forces = np.frombuffer(self.forces).reshape(-1, self.torque_count)
        np.fmax(self.force_max, np.fmax.reduce(forces, axis=0), out=self.force_max)
        np.fmin(self.force_min, np.fmin.reduce(forces, axis=0), out=self.force_min)
        if self.springs:
            deflections = np.frombuffer(self.deflections).reshape(-1, len(self.springs))
            np.fmax(self.spring_max, np.fmax.reduce(deflections, axis=0), out=self.spring_max)
            np.fmin(self.spring_min, np.fmin.reduce(deflections, axis=0), out=self.spring_min)
        for i, (_, k, cap) in enumerate(self.servos):
            capped = np.abs(forces[:, k]) >= cap  # at the Torque Limit cap, either way
            run, longest = self.saturated_steps[i], self.saturated_longest[i]
            if capped.all():
                run += len(capped)
                longest = max(longest, run)
            elif capped.any():
                # runs of True: starts and ends of the padded series
                edges = np.flatnonzero(np.diff(np.concatenate(([0], capped.view(np.int8), [0]))))
                lengths = edges[1::2] - edges[::2]
                first = lengths[0] + run if capped[0] else run
                longest = max(longest, first, int(lengths.max()))
                run = int(lengths[-1]) if capped[-1] else 0
            else:
                run = 0
            self.saturated_steps[i], self.saturated_longest[i] = run, longest
        self.forces, self.deflections = array("d"), array("d")

    def summary(self) -> dict[str, dict[str, float]]:
        """The peaks since the last reset, by joint: the spring torque on the output including
        damping and the hard stop [N m], the spring deflection [deg], the servo output torque
        [N m] and the longest time at the Torque Limit cap [s]."""
        self.fold()
        out: dict[str, dict[str, float]] = {
            "peak_spring_torque_nm": {},
            "peak_spring_deflection_deg": {},
            "peak_servo_torque_nm": {},
            "longest_saturation_s": {},
        }
        for i, (name, k) in enumerate(self.springs):
            out["peak_spring_torque_nm"][name] = float(max(self.force_max[k], -self.force_min[k]))
            out["peak_spring_deflection_deg"][name] = math.degrees(
                max(self.spring_max[i], -self.spring_min[i])
            )
        for i, (name, k, _) in enumerate(self.servos):
            out["peak_servo_torque_nm"][name] = float(max(self.force_max[k], -self.force_min[k]))
            out["longest_saturation_s"][name] = self.saturated_longest[i] * self.dt_s
        return out
