"""sea-arm: series elastic actuators for social-robot arms in PyBullet.

The public API, by what it is for:

- attach SEA behaviour to your own PyBullet body: :func:`seaify`, :func:`attach`,
  :class:`SeaRobot`, :class:`RobotModel`;
- run the scenarios: :func:`build_config`, :func:`run_scenario`, :class:`Simulation`;
- the models: :class:`SpringModel`, :class:`DynamixelServo`, :class:`InteractionEstimator`,
  :func:`hybrid_step` (with :class:`HybridParams`, :class:`HybridState`, :class:`HybridInputs`);
- errors: :class:`SeaArmError` (base), :class:`ConfigError`, :class:`ModelError`.
"""

from importlib.metadata import PackageNotFoundError as _NotInstalled
from importlib.metadata import version as _version

from ._quiet import import_pybullet_quietly

try:
    __version__ = _version("sea-arm")
except _NotInstalled:  # a source tree on sys.path, not installed
    __version__ = "0+unknown"

import_pybullet_quietly()

from .actuator.servo import DynamixelServo  # noqa: E402
from .actuator.spring import SpringModel  # noqa: E402
from .control.hybrid import HybridInputs, HybridParams, HybridState, hybrid_step  # noqa: E402
from .errors import ConfigError, ModelError, SeaArmError  # noqa: E402
from .model.dynamics import RobotModel  # noqa: E402
from .robot.attach import attach  # noqa: E402
from .robot.estimator import InteractionEstimator  # noqa: E402
from .robot.sea_robot import SeaRobot  # noqa: E402
from .robot.seaify import seaify  # noqa: E402
from .runner.run import build_config, run_scenario  # noqa: E402
from .world.simulation import Simulation  # noqa: E402

__all__ = [
    "__version__",
    "ConfigError",
    "DynamixelServo",
    "HybridInputs",
    "HybridParams",
    "HybridState",
    "InteractionEstimator",
    "ModelError",
    "RobotModel",
    "SeaArmError",
    "SeaRobot",
    "Simulation",
    "SpringModel",
    "attach",
    "build_config",
    "hybrid_step",
    "run_scenario",
    "seaify",
]
