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
    "no bench rounds": (["bench", "--campaign-rounds", "0"], "--campaign-rounds"),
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
    # output folders: someone else's files are never replaced, nor the folder a user stands in
    "out holds someone's files": (["run", "bench-fixed", "--out", "mine"], "--out"),
    "out is the current folder": (["run", "bench-fixed", "--out", "."], "--out"),
    "out is an empty string": (["run", "bench-fixed", "--out", ""], "--out"),
    "out holds the run's input": (["run", "bench-fixed", "--set",
                                   "springs.bench.curve_csv=mine/curve.csv", "--out", "mine"],
                                  "mine/curve.csv"),
    "campaign into someone's folder": (["campaign", "handshake", "--samples", "2", "--out",
                                        "mine"], "--out"),
    "campaign of 100000 workers": (["campaign", "handshake", "--samples", "2", "--workers",
                                    "100000", "--out", "c"], "--workers"),
    "campaign of a trillion people": (["campaign", "handshake", "--samples", "999999999999",
                                       "--out", "c"], "--samples"),
    "a scheduler for the local pool": (["campaign", "handshake", "--samples", "2", "--scheduler",
                                        "tcp://127.0.0.1:1", "--out", "c"], "--scheduler"),
    "an http scheduler": (["campaign", "handshake", "--samples", "2", "--backend", "dask",
                           "--scheduler", "http://x", "--out", "c"], "--scheduler"),
    "compare overriding its controllers": (["compare", "bench-fixed", "--set",
                                            "controller.mode=rigid", "--out", "cmp"],
                                           "controller.mode"),
    "seaify a zero axis": (["seaify", "zero.urdf", "--joint", "j1", "--out", "x.urdf"], "axis"),
    "seaify crossed limits": (["seaify", "lim.urdf", "--joint", "j1", "--out", "x.urdf"],
                              "lower"),
    "check a folder": (["check", "mine"], "URDF"),
    "check seed below zero": (["check", ARM, "--seed", "-1"], "--seed"),
    "seaify over someone's file": (["seaify", ARM, "--joint", "elbow", "--out", "mine.urdf"],
                                   "--out"),
    "a .sea.toml with a controller": (["check", ARM, "bad_sea.toml"], "controller"),
    "seaify a dangling joint": (["seaify", "ghost.urdf", "--joint", "j1", "--out", "x.urdf"],
                                "ghost"),
    "identify with a negative P gain": (["identify", "x.csv", "--p-gain", "-5"], "--p-gain"),
    "identify a stop inside the design": (["identify", "x.csv", "--hard-stop-deg", "5"],
                                          "--hard-stop-deg"),
    "a sweep of a million spires": (["spring", "design", "--target-ks-nm-per-deg", "0.064",
                                     "--max-torque-nm", "0.64", "--spires", "0", "1000000",
                                     "--out", "sd"], "--spires"),
    "a coil step of zero": (["spring", "design", "--target-ks-nm-per-deg", "0.064",
                             "--max-torque-nm", "0.64", "--coil-mm", "2", "4", "0", "--out",
                             "sd"], "--coil-mm"),
    "a hole wider than the spring": (["spring", "design", "--target-ks-nm-per-deg", "0.064",
                                      "--max-torque-nm", "0.64", "--od-mm", "10", "--id-mm",
                                      "20", "--out", "sd"], "--id-mm"),
    "a geometry with one key": (["spring", "analyse", "part.toml"], "missing"),
    "one bus ID for two devices": (["hw", "emulate", "--servo-id", "1", "--encoder-id", "1"],
                                   "--encoder-id"),
    "emulator status in /proc": (["hw", "emulate", "--status", "/proc/x.json"], "--status"),
    "physics off the controller's period": (["run", "bench-fixed", "--set",
                                             "physics.rate_hz=1001"], "physics.rate_hz"),
}  # fmt: skip
LINK = (
    '<link name="{}"><inertial><mass value="0.05"/><inertia ixx="1e-4" iyy="1e-4" '
    'izz="1e-4" ixy="0" ixz="0" iyz="0"/></inertial></link>'
)
BAD_URDF = ('<robot name="r">' + LINK.format("base") + LINK.format("l1") +
            '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
            '<axis xyz="{axis}"/><limit lower="{lower}" upper="1.5" effort="5" velocity="5"/>'
            "</joint></robot>")  # fmt: skip


@pytest.mark.parametrize("argv, key", list(CASES.values()), ids=list(CASES))
def test_bad_input_is_one_line_and_leaves_nothing(argv, key, tmp_path):
    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "bad.toml").write_text("garbage = [\n")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("precious")
    (tmp_path / "mine" / "curve.csv").write_text("deflection_deg,torque_nm\n0,0\n5,0.33\n10,0.66\n")
    (tmp_path / "zero.urdf").write_text(BAD_URDF.format(axis="0 0 0", lower=-1.5))
    (tmp_path / "lim.urdf").write_text(BAD_URDF.format(axis="0 0 1", lower=2.0))
    ghost = BAD_URDF.format(axis="0 0 1", lower=-1.5).replace(
        'child link="l1"', 'child link="ghost"'
    )
    (tmp_path / "ghost.urdf").write_text(ghost)
    (tmp_path / "part.toml").write_text('[geometry]\nfamily = "spiral"\n')
    (tmp_path / "mine.urdf").write_text("mine")
    (tmp_path / "bad_sea.toml").write_text('[controller]\nmode = "rigid"\n')
    before = sorted(p.name for p in tmp_path.iterdir())
    done = subprocess.run([sys.executable, "-m", "sea_arm.cli", *argv], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)  # fmt: skip
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), done.stderr
    assert key in lines[0] and "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written
    assert (tmp_path / "afile").read_text() == "not a folder"
    assert sorted(p.name for p in (tmp_path / "mine").iterdir()) == ["curve.csv", "notes.txt"]
    assert (tmp_path / "mine.urdf").read_text() == "mine"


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


def test_a_huge_bad_value_is_named_not_printed(tmp_path):
    value = "[" + ", ".join(["1e6"] * 20000) + "]"
    done = subprocess.run([sys.executable, "-m", "sea_arm.cli", "run", "bench-fixed", "--set",
                           f"scenario.push_force_n={value}"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120)  # fmt: skip
    assert done.returncode == 2 and "scenario.push_force_n" in done.stderr
    assert len(done.stderr) < 600 and "characters)" in done.stderr, done.stderr[:300]
