"""Bench pushes straddling the threshold, and pushes by a hand that yielding relieves."""

from __future__ import annotations

import pytest

from sea_arm.runner import build_config, run_scenario

LEVER_M = 0.15  # the bench's tip from its axis
TAU0_NM = 0.2  # the bench's default threshold


def _fixed(tmp_path, name, sets):
    config = build_config("bench-fixed", sets=sets)
    return run_scenario("bench-fixed", config, tmp_path / name, replay=False)


def test_force_pushes_straddling_the_threshold_switch_only_above_it(tmp_path):
    forces = [s * f * TAU0_NM / LEVER_M for f in (0.8, 1.1) for s in (1, -1)]
    m = _fixed(tmp_path, "straddle", [f"scenario.push_force_n={forces}"])
    switched = [v is not None for v in m["transmitted_torque_at_switch_nm"]]
    assert switched == [False, False, True, True]  # 0.8 tau0 both signs: no; 1.1 tau0: yes
    assert m["switch_count"] == 2


def test_a_hand_push_is_relieved_by_yielding_a_force_push_is_not(tmp_path):
    pushes = "scenario.push_force_n=[8.0, -8.0]"
    timing = ["scenario.push_start_s=[1.0, 4.0]", "scenario.push_rise_s=[0.2, 0.2]",
              "scenario.push_hold_s=[0.8, 0.8]", "scenario.push_release_s=[0.2, 0.2]",
              "scenario.duration_s=7.0"]  # fmt: skip
    hand = _fixed(tmp_path, "hand", [pushes, "scenario.push_kind=hand", *timing])
    force = _fixed(tmp_path, "force", [pushes, "scenario.push_kind=force", *timing])
    for k in range(2):
        # the force source transmits its full 1.2 N m however far the arm yields
        assert abs(force["transmitted_torque_end_of_hold_nm"][k]) == pytest.approx(8.0 * LEVER_M)
        # the hand's push falls once the arm yields: under the threshold's neighbourhood
        at_switch = abs(hand["transmitted_torque_at_switch_nm"][k])
        assert at_switch > TAU0_NM
        assert abs(hand["transmitted_torque_end_of_hold_nm"][k]) < at_switch
        assert abs(hand["transmitted_torque_end_of_hold_nm"][k]) < 0.2 * 8.0 * LEVER_M
    assert hand["max_deviation_deg"] < force["max_deviation_deg"]
