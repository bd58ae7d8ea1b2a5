"""Safety tests of your own robot, as you would keep them in your own repository.

The robot: pybullet_data's KUKA iiwa with its wrist (lbr_iiwa_joint_6, lbr_iiwa_joint_7) turned
into X-series SEAs, every other joint held stiff. The fixture below builds it once per session
(seaify, then `sea-arm robot init`); in your repository you would commit the robot.toml instead.

    pytest examples/                       # the plugin comes with the sea-arm package
    pytest examples/ --sea-samples 100     # a bigger population for the campaign test
    pytest examples/ -m sea_safety         # only the safety tests

Each failure names the criterion, the joint, the value, the bound and the command that
replays the run. Results are cached in .pytest_cache: a second run takes seconds.
"""

import os
import warnings

import pybullet_data
import pytest

from sea_arm.robot import seaify
from sea_arm.runner.robot_init import init_robot

KUKA = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")
WRIST = {"lbr_iiwa_joint_6": "xm540-eq1", "lbr_iiwa_joint_7": "xm430-eq1"}


@pytest.fixture(scope="session")
def robot(tmp_path_factory) -> str:
    """The SEA-ified iiwa's robot description (a path, as `--set robot=` takes it)."""
    folder = tmp_path_factory.mktemp("iiwa")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # seaify's and robot init's notes
        seaify(KUKA, WRIST, folder / "iiwa_sea.urdf")
        init_robot(folder / "iiwa_sea.urdf", "lbr_iiwa_link_7", folder / "iiwa.robot.toml",
                   palm_m=(0.0, 0.0, 0.05))  # fmt: skip
    return str(folder / "iiwa.robot.toml")


@pytest.mark.sea_safety
def test_a_tug_during_the_handshake_is_safe(sea_run, robot):
    run = sea_run("handshake-tug", robot=robot)
    run.assert_safe()
    run.assert_contact_force_below(40.0)


@pytest.mark.sea_safety
def test_the_wave_survives_a_bump(sea_run, robot):
    sea_run("wave-bump", robot=robot).assert_safe()


@pytest.mark.sea_safety
def test_a_population_of_handshakes_is_safe(sea_campaign, robot):
    sea_campaign("handshake", robot=robot).assert_safe()
