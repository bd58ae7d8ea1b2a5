"""Attach SEA behaviour to a body in your own PyBullet client.

::

    import pybullet as p
    from sea_arm import attach, seaify

    seaify("kuka.urdf", {"lbr_iiwa_joint_4": "ph54-100-eq1"}, "kuka_sea.urdf")
    client = p.connect(p.DIRECT)
    p.setTimeStep(0.001, physicsClientId=client)
    body = p.loadURDF("kuka_sea.urdf", useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE,
                      physicsClientId=client)
    robot = attach(client, body, "kuka_sea.urdf")          # reads kuka_sea.sea.toml
    robot.reset({"lbr_iiwa_joint_4": 0.9})
    while True:
        robot.step({"lbr_iiwa_joint_4": 0.9})               # before every stepSimulation
        p.stepSimulation(physicsClientId=client)

The physics rate and gravity are read from the client; changing either afterwards is an error at
the next ``step``. Joints that have no servo in the configuration stay the user's: sea-arm reads
them (their angles enter the gravity model) and never drives them. Nothing is global: robots in
one client, or in several clients, are independent. The design check (:mod:`sea_arm.robot.sizing`)
runs on every SEA: a joint that cannot hold its link somewhere in the arm's range is refused unless
``force=True``; a joint near a limit gets a one-line :class:`~sea_arm.errors.SizingWarning`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet as pb

from ..config.build import read_sea_toml
from ..config.schema import (
    CUSTOM_ROBOT,
    Config,
    ControllerConfig,
    EstimatorConfig,
    PhysicsConfig,
    SensorConfig,
    ServoConfig,
    SpringConfig,
)
from ..errors import ConfigError, ModelError
from ..model.dynamics import RobotModel
from .sea_robot import SeaRobot
from .sizing import check_design, enforce

MIN_PHYSICS_RATE_HZ = 500.0  # the explicit servo oscillates at 240-500 Hz (urdf/README.md)


def attach(
    client_id: int,
    body_id: int,
    urdf_path: str | Path,
    sea_toml: str | Path | None = None,
    *,
    servos: dict[str, ServoConfig] | None = None,
    springs: dict[str, SpringConfig] | None = None,
    controller: ControllerConfig | None = None,
    sensors: SensorConfig | None = None,
    estimator: EstimatorConfig | None = None,
    seed: int = 0,
    force: bool = False,
) -> SeaRobot:
    """A :class:`~sea_arm.robot.SeaRobot` driving the SEAs of ``body_id`` in ``client_id``.

    Args:
        client_id: the PyBullet physics client holding the body.
        body_id: the body, loaded from ``urdf_path`` with ``URDF_USE_INERTIA_FROM_FILE``.
        urdf_path: its URDF (SEAs as ``J_motor`` / ``J_spring`` pairs, e.g. from
            :func:`sea_arm.robot.seaify.seaify`).
        sea_toml: springs and servos by SEA name (default: ``urdf_path`` with suffix
            ``.sea.toml``, as :func:`~sea_arm.robot.seaify.seaify` writes it); ``servos`` and
            ``springs`` override it.
        controller: the controller's settings (default if omitted).
        sensors: the sensors' settings (default if omitted).
        estimator: the estimator's settings (default if omitted).
        seed: sensor-noise seed.
        force: attach although the design check finds an SEA that cannot hold its link.

    Raises:
        SizingError: an SEA cannot hold its link somewhere in the arm's range (without
            ``force``).
    """
    urdf_path = Path(urdf_path)
    if not pb.isConnected(client_id):
        raise ConfigError("client_id", client_id, "a connected PyBullet client")
    model = RobotModel(urdf_path)
    tables: dict = {"servos": {}, "springs": {}}
    toml_path = Path(sea_toml) if sea_toml is not None else urdf_path.with_suffix(".sea.toml")
    if toml_path.exists():
        tables["servos"], tables["springs"] = read_sea_toml(toml_path)
    elif sea_toml is not None:
        raise ConfigError("sea_toml", str(sea_toml), "an existing TOML file")
    tables["servos"].update(servos or {})
    tables["springs"].update(springs or {})
    if not model.seas:
        raise ModelError(f"{urdf_path.name} has no SEA (no J_motor / J_spring pair): seaify it")
    params = pb.getPhysicsEngineParameters(physicsClientId=client_id)
    rate = 1.0 / params["fixedTimeStep"]
    if rate < MIN_PHYSICS_RATE_HZ:
        raise ConfigError(
            "physics rate", round(rate, 1),
            f">= {MIN_PHYSICS_RATE_HZ:.0f} Hz for the explicit servo model: call "
            "pybullet.setTimeStep(0.001) before attaching",
        )  # fmt: skip
    gravity = np.array([params[f"gravityAcceleration{axis}"] for axis in "XYZ"])
    model.model.gravity.linear = gravity
    config = Config(
        robot=CUSTOM_ROBOT,
        seed=seed,
        physics=PhysicsConfig(
            rate_hz=1.0 / params["fixedTimeStep"], gravity_m_per_s2=float(np.linalg.norm(gravity))
        ),  # fmt: skip
        sensors=sensors or SensorConfig(),
        estimator=estimator or EstimatorConfig(),
        controller=controller or ControllerConfig(),
        servos=tables["servos"],
        springs=tables["springs"],
    )
    from ..model.checks import warn_model_problems

    warn_model_problems(urdf_path)
    enforce(check_design(model, config.servos, config.springs), force, "force=True")
    robot = SeaRobot(
        client_id, body_id, model, config, np.random.default_rng(seed), load_aware=True
    )
    robot.watch_physics()
    return robot
