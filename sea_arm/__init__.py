"""sea-arm: series elastic actuators for social-robot arms in PyBullet.

The public API, by what it is for:

- attach SEA behaviour to your own PyBullet body: :func:`seaify`, :func:`attach`,
  :class:`SeaRobot`, :class:`RobotModel`;
- run the scenarios: :func:`build_config`, :func:`run_scenario`, :class:`Simulation`;
- the models: :class:`SpringModel`, :class:`DynamixelServo`, :class:`InteractionEstimator`,
  :func:`hybrid_step` (with :class:`HybridParams`, :class:`HybridState`, :class:`HybridInputs`);
- errors: :class:`SeaArmError` (base), :class:`ConfigError`, :class:`ModelError`.
"""

from .attach import attach
from .controller import HybridInputs, HybridParams, HybridState, hybrid_step
from .errors import ConfigError, ModelError, SeaArmError
from .estimator import InteractionEstimator
from .model import RobotModel
from .robot import SeaRobot
from .runner import build_config, run_scenario
from .seaify import seaify
from .servo import DynamixelServo
from .simulation import Simulation
from .spring import SpringModel

__all__ = [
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
