"""Bad input from a CLI user: exit 2, one ``error:`` line naming the key, the value and what is
expected, no traceback, and no file left behind."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ARM = str(Path(__file__).resolve().parents[1] / "urdf" / "social_arm.urdf")

CASES = {
    "stiffness 1e12": (["run", "bench-fixed", "--set", "springs.bench.ks_nm_per_deg=1e12"],
                       "springs.bench.ks_nm_per_deg"),
    "push of a meganewton": (["run", "bench-fixed", "--set",
                              "scenario.push_force_n=[1e6, -0.6, 2.5, -2.5]"],
                             "scenario.push_force_n"),
    "push after the end": (["run", "bench-fixed", "--set",
                            "scenario.push_start_s=[1, 3, 5, 100]"], "duration_s"),
    "push lists of two lengths": (["run", "bench-fixed", "--set", "scenario.push_force_n=[1]"],
                                  "push_force_n"),
    "physics at 10 MHz": (["run", "bench-fixed", "--set", "physics.rate_hz=1e7"],
                          "physics.rate_hz"),
    "negative bench time": (["bench", "--seconds", "-1"], "--seconds"),
    "zero repeats": (["bench", "--seconds", "0", "--repeats", "0"], "--seconds"),
    "zero repeats alone": (["bench", "--repeats", "0"], "--repeats"),
    "one-person bench campaign": (["bench", "--campaign-samples", "1"], "--campaign-samples"),
    "viz speed nan": (["run", "bench-fixed", "--viz", "meshcat", "--viz-speed", "nan"],
                      "--viz-speed"),
    "out is a file": (["run", "bench-fixed", "--out", "afile"], "--out"),
    "out in /proc": (["run", "bench-fixed", "--out", "/proc/sea-arm-x"], "--out"),
    "seaify into a missing folder": (["seaify", ARM, "--joint", "elbow", "--out",
                                      "missing/x.urdf"], "--out"),
    "malformed presets": (["seaify", ARM, "--joint", "elbow", "--presets", "bad.toml", "--out",
                           "x.urdf"], "--presets"),
    "unknown key": (["run", "bench-fixed", "--set", "controller.nosuch=1"], "nosuch"),
    "missing config": (["run", "bench-fixed", "--config", "missing.toml"], "--config"),
    "config is a folder": (["run", "bench-fixed", "--config", "."], "--config"),
    "unknown scenario": (["run", "nosuch"], "nosuch"),
    "campaign of zero": (["campaign", "handshake", "--samples", "0", "--out", "c"], "--samples"),
    "campaign into a file": (["campaign", "handshake", "--samples", "2", "--out", "afile"],
                             "--out"),
    "report of nothing": (["report", "nowhere"], "nowhere"),
    "tug of a kilonewton": (["run", "handshake", "--set", "scenario.tug_force_n=[1000, 0, 0]"],
                            "tug_force_n"),
    "seed below zero": (["run", "bench-fixed", "--seed", "-1"], "seed"),
    "a 500 kg payload": (["run", "arm-hold", "--set", "plant.payload_kg=500"], "plant.payload_kg"),
    "threshold nan": (["run", "bench-fixed", "--set", "springs.bench.tau0_nm=nan"], "tau0_nm"),
}  # fmt: skip


@pytest.mark.parametrize("argv, key", list(CASES.values()), ids=list(CASES))
def test_bad_input_is_one_line_and_leaves_nothing(argv, key, tmp_path):
    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "bad.toml").write_text("garbage = [\n")
    before = sorted(p.name for p in tmp_path.iterdir())
    done = subprocess.run([sys.executable, "-m", "sea_arm.cli", *argv], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert key in lines[0] and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
    assert (tmp_path / "afile").read_text() == "not a folder"


def _parsers(parser):
    import argparse

    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for child in action.choices.values():
                yield from _parsers(child)


def test_every_option_of_every_command_explains_itself():
    import argparse

    from sea_arm.cli import build_parser

    parser = build_parser()
    missing = [
        f"{p.prog} {a.option_strings or a.dest}"
        for p in _parsers(parser)
        for a in p._actions
        if not isinstance(
            a, (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction)
        )
        and not a.help  # fmt: skip
    ]
    assert not missing
    run = next(p for p in _parsers(parser) if p.prog == "sea-arm run")
    assert "bench-fixed" in run.format_help()  # the scenarios are listed


def test_version_and_no_banner():
    done = subprocess.run([sys.executable, "-m", "sea_arm.cli", "--version"], capture_output=True,
                          text=True, timeout=60)  # fmt: skip
    assert done.returncode == 0 and done.stdout.startswith("sea-arm ")
    listed = subprocess.run([sys.executable, "-m", "sea_arm.cli", "list"], capture_output=True,
                            text=True, timeout=60)  # fmt: skip
    assert "pybullet build time" not in listed.stdout + listed.stderr
