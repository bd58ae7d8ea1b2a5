"""Shared fixtures and tolerances (named, with units)."""

from __future__ import annotations

import pybullet as pb
import pytest

from sea_arm.config import default_config
from sea_arm.model import RobotModel
from sea_arm.presets import ROBOTS


@pytest.fixture(params=sorted(ROBOTS))
def robot_name(request) -> str:
    return request.param


@pytest.fixture
def client():
    cid = pb.connect(pb.DIRECT)
    yield cid
    pb.disconnect(cid)


def load(client_id: int, robot: str) -> tuple[int, RobotModel]:
    path = ROBOTS[robot].urdf
    body = pb.loadURDF(
        str(path), useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client_id
    )
    return body, RobotModel(path)


def config_for(robot: str, **sections):
    """Default config of ``robot`` with sections replaced, e.g. sensors=SensorConfig(ideal=True)."""
    import dataclasses

    return dataclasses.replace(default_config(robot), **sections)
