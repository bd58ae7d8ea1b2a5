"""The elbow fold (sea_arm/scenarios/clamp.py): an SEA closing on a forearm caught between its
links, against the closed form from the servo's cap and the lever arm, and the hybrid
controller's yield."""

from __future__ import annotations

import numpy as np
import pytest

from sea_arm.catalogue import DYNAMIXEL
from sea_arm.model.description import ROBOTS
from sea_arm.model.dynamics import RobotModel
from sea_arm.runner import build_config, run_scenario
from sea_arm.safety.pfl.gesture import joint_series
from sea_arm.safety.verdict import clamp_failures

IDEAL = ["plant.published_friction=false"]


def _held_gravity(folder, joint: str) -> float:
    """The gravity torque at ``joint``'s output in the pose held at the end of the hold, from
    the log and an independent Pinocchio model."""
    log = dict(np.load(folder / "log.npz"))
    model = RobotModel(ROBOTS["arm"].urdf)
    q, _ = joint_series(log, model)
    t = log["time_s"]
    k = int(np.flatnonzero(t < t.max() - 2.0)[-1])  # the hold's end: return and settle are 2 s
    return float(model.gravity(q[k])[model.v_index[f"{joint}_spring"]])


def test_a_rigid_elbow_clamps_with_its_servo_cap_over_the_lever(tmp_path):
    lever = 0.06
    sets = IDEAL + ["controller.mode=rigid", f"scenario.lever_m={lever}"]
    metrics = run_scenario("elbow-fold", build_config("elbow-fold", sets=sets), tmp_path,
                           replay=False, report=False)  # fmt: skip
    clamp = metrics["clamp"]
    # the MX-28's cap: stall torque at 12 V times Torque Limit 374 of 1023 (the datasheet)
    stall, _ = DYNAMIXEL["MX-28"].at_supply(12.0)
    cap = stall * 374 / 1023
    gravity = _held_gravity(tmp_path, clamp["joint"])
    expected = (cap - clamp["closing_sign"] * gravity) / lever
    assert clamp["joint"] == "elbow"
    assert clamp["held_force_n"] == pytest.approx(expected, rel=0.02)
    assert clamp["closed_form_force_n"]["servo_cap"] == pytest.approx(expected, rel=1e-3)
    assert clamp["pass"] and not clamp_failures(clamp)


def test_the_hybrid_controller_yields_to_its_threshold_and_a_short_lever_fails(tmp_path):
    hybrid = run_scenario("elbow-fold", build_config("elbow-fold", sets=IDEAL), tmp_path / "h",
                          replay=False, report=False)["clamp"]  # fmt: skip
    threshold = hybrid["closed_form_force_n"]["threshold"]
    # it holds near tau0 / lever, far under what its cap would press with
    assert threshold <= hybrid["held_force_n"] <= 1.25 * threshold
    assert hybrid["held_force_n"] < 0.5 * hybrid["closed_form_force_n"]["servo_cap"]
    # a hand caught 5 mm from the axis: the cap's 183 N is over the hand's 140 N quasi-static
    # limit (its tissue takes 2.4 mm, 28 deg of the joint at that lever: the goal goes 60 deg on)
    sets = IDEAL + ["controller.mode=rigid", "scenario.lever_m=0.005", "scenario.region=hand",
                    "scenario.overdrive_deg=60"]  # fmt: skip
    tight = run_scenario("elbow-fold", build_config("elbow-fold", sets=sets), tmp_path / "r",
                         replay=False, report=False)["clamp"]  # fmt: skip
    assert tight["held_force_n"] == pytest.approx(tight["closed_form_force_n"]["servo_cap"],
                                                  rel=0.02)  # fmt: skip
    assert tight["peak_force_n"] > 140.0 and not tight["pass"]
    assert tight["time_above_limit_s"] > tight["hold_s"]
    assert any("quasi-static limit 140 N" in f for f in clamp_failures(tight))
