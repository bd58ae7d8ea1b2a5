"""Independent-engine checks: the project's URDFs compiled by MuJoCo, compared with what
sea-arm's PyBullet simulation does (``sea-arm validate``).

MuJoCo is a development dependency only (``pip install -e '.[dev]'``); the product stays a
PyBullet extension. :mod:`.mujoco_model` builds the reference model (reflected rotor inertias as
``dof_armature``, springs as native joint stiffness and damping, a holding servo as a linear
spring-damper on the motor joint), :mod:`.checks` runs the comparisons.
"""

from .checks import Check, run_validation

__all__ = ["Check", "run_validation"]
