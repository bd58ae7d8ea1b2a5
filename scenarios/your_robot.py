"""Your own robot, end to end, on a robot from pybullet_data: the KUKA iiwa.

    python scenarios/your_robot.py [--out runs/your-robot] [--samples 20]

seaify (its elbow, lbr_iiwa_joint_4, becomes a PH54-100 SEA; its wrist, lbr_iiwa_joint_6, an
XM540 SEA; the other five joints have no servo and are held stiff) -> robot init (the hand is
the flange, lbr_iiwa_link_7) -> handshake-tug -> a seeded campaign -> PFL of the wave -> the
report, each a sea-arm command as the README's "Your own robot" shows them. Everything goes to
--out; the commands are printed as they run.

The verdicts are the tool's, not this script's: on this 22 kg arm the PH54 servo model reads as
overloaded in every gesture (its goal stepped at 100 Hz into a very stiff P loop; see the
README), which is what a designer would then look into.
"""

import argparse
import os
import shlex
import sys
from pathlib import Path

import pybullet_data

from sea_arm.cli import main


def sea_arm(*argv: str) -> int:
    print("$ sea-arm " + shlex.join(argv), flush=True)
    status = main(list(argv))
    if status not in (0, 1):
        sys.exit(status)
    return status


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/your-robot", help="results folder")
    parser.add_argument("--samples", type=int, default=20, help="people in the campaign")
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    kuka = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")
    urdf, robot = out / "iiwa_sea.urdf", out / "iiwa.robot.toml"
    sea_arm("seaify", kuka, "--joint", "lbr_iiwa_joint_4=ph54-100-eq1",
            "--joint", "lbr_iiwa_joint_6=xm540-eq1", "--out", str(urdf))  # fmt: skip
    sea_arm("robot", "init", str(urdf), "--hand", "lbr_iiwa_link_7", "--out", str(robot))
    sets = ["--set", f"robot={robot}"]
    sea_arm("run", "handshake-tug", *sets, "--out", str(out / "handshake-tug"))
    sea_arm("campaign", "handshake", "--samples", str(args.samples), *sets,
            "--out", str(out / "campaign"), "--quiet")  # fmt: skip
    sea_arm("pfl", "wave", *sets, "--out", str(out / "pfl-wave"))
    sea_arm("report", str(out / "handshake-tug"))
