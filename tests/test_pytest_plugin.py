"""The pytest plugin (issue 28): a user's safety tests of their own robot, run as a user would
(pytester, in a fresh folder, the plugin found through its entry point)."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest_plugins = ["pytester"]
EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "test_my_robot_safety.py"


def test_the_example_user_robot_tests_pass_through_the_plugin(pytester):
    pytester.makepyfile(test_my_robot_safety=EXAMPLE.read_text())
    result = pytester.runpytest_subprocess("--sea-samples", "3", "-m", "sea_safety", "-p",
                                           "no:randomly")  # fmt: skip
    result.assert_outcomes(passed=3)


def test_a_failing_safety_test_names_criterion_joint_value_bound_and_replay(pytester):
    pytester.makepyfile(
        """
        import pytest

        @pytest.mark.sea_safety
        def test_rigid(sea_run):
            run = sea_run("handshake-tug", sets=["controller.mode=rigid"])
            run.assert_no_overload()

        def test_cached(sea_run):
            assert sea_run("handshake-tug", sets=["controller.mode=rigid"]).cached
        """
    )
    result = pytester.runpytest_subprocess(".", "-k", "rigid")
    result.assert_outcomes(failed=1)
    text = result.stdout.str()
    assert "handshake-tug: servo overload: elbow:" in text  # the rigid elbow saturates
    assert "bound less than 20 ms at the cap" in text
    assert "replay: sea-arm run handshake-tug --set controller.mode=rigid --seed 0" in text
    cached = pytester.runpytest_subprocess(".", "-k", "cached")  # the second session: cached
    cached.assert_outcomes(passed=1)


def test_the_plugin_registers_its_option_and_marker(pytester):
    result = pytester.runpytest_subprocess("--markers")
    assert "sea_safety" in result.stdout.str()
    result = pytester.runpytest_subprocess("--help")
    assert "--sea-samples=N" in result.stdout.str()


def test_campaign_failures_list_replays(tmp_path):
    """A campaign with failing people lists each with its criteria and replay command."""
    from sea_arm.pytest_plugin import SeaCampaign

    rows = [{"index": 3, "ok": False, "failures": ["elbow servo overload"]},
            {"index": 4, "ok": True, "failures": []}]  # fmt: skip
    campaign = SeaCampaign("handshake", rows, {}, tmp_path, {3: "sea-arm run handshake --x"})
    with pytest.raises(pytest.fail.Exception, match=r"(?s)1 of 2 people fail.*#3: elbow servo "
                       r"overload; replay: sea-arm run handshake --x"):  # fmt: skip
        campaign.assert_safe()
