"""Runs: files written, logs deterministic for a seed, the CLI's list and summary."""

from __future__ import annotations

import json

import numpy as np

from sea_arm.cli import main
from sea_arm.runner import build_config, run_scenario

QUICK = [
    "scenario.poses=2",
    "scenario.settle_s=0.5",
    "scenario.measure_s=0.2",
    "sensors.noise_std_deg=0.05",
]


def test_same_seed_same_log(tmp_path):
    logs = []
    for name in ("a", "b", "c"):
        seed = 5 if name != "c" else 6
        config = build_config("arm-hold", sets=QUICK, seed=seed)
        run_scenario("arm-hold", config, tmp_path / name)
        logs.append(np.load(tmp_path / name / "log.npz"))
    assert set(logs[0].files) == set(logs[1].files)
    for key in logs[0].files:
        np.testing.assert_array_equal(logs[0][key], logs[1][key])
    assert not np.array_equal(logs[0]["elbow.arm_rad"], logs[2]["elbow.arm_rad"])


def test_run_writes_config_metrics_and_log(tmp_path, capsys):
    out = tmp_path / "hold"
    assert (
        main(["run", "arm-hold", "--out", str(out), *sum((["--set", s] for s in QUICK), [])]) == 0
    )
    printed = capsys.readouterr().out
    assert "results in" in printed and "max_abs_tau_interaction_nm" in printed
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["max_abs_tau_interaction_nm"]) == {"shoulder_pitch", "elbow"}
    log = np.load(out / "log.npz")
    for key in (
        "time_s",
        "elbow.motor_rad",
        "elbow.spring_rad",
        "elbow.arm_rad",
        "elbow.spring_torque_nm",
        "elbow.tau_interaction_nm",
        "shoulder_roll.arm_rad",
    ):
        assert key in log.files
    np.testing.assert_allclose(
        log["elbow.arm_rad"], log["elbow.motor_rad"] + log["elbow.spring_rad"]
    )
    # the config written can be read back and gives the same configuration
    again = build_config("arm-hold", config_file=out / "config.toml")
    assert again == build_config("arm-hold", sets=QUICK)


def test_list_names_the_scenarios(capsys):
    assert main(["list"]) == 0
    assert "arm-hold" in capsys.readouterr().out


def test_every_scenario_has_its_script():
    """scenarios/ holds one script per scenario (the README's layout says so), each running the
    scenario its name says."""
    import ast
    from pathlib import Path

    folder = Path(__file__).resolve().parent.parent / "scenarios"
    from sea_arm import scenarios

    for scenario in scenarios.all_scenarios():
        script = folder / (scenario.name.replace("-", "_") + ".py")
        assert script.is_file(), f"no {script.name} for {scenario.name}"
        names = {n.value for n in ast.walk(ast.parse(script.read_text()))
                 if isinstance(n, ast.Constant) and n.value == scenario.name}  # fmt: skip
        assert names == {scenario.name}, script.name
