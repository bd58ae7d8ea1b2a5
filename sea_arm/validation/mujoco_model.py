"""The project's URDFs as MuJoCo models, the reference for :mod:`sea_arm.validation.checks`.

MuJoCo compiles a URDF once the top-level ``<material>`` and every ``<visual>`` are stripped and
a ``<mujoco><compiler .../></mujoco>`` element keeps every link a body with its file inertia.
Joints are found by name, never by index. Contacts and constraints are off: the checks stay
inside the joint ranges.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import SeaArmError

REFERENCE_TIMESTEP_S = 1.0e-4  # RK4 at 0.1 ms: the reference integration [s]

COMPILER = {
    "discardvisual": "true",
    "fusestatic": "false",
    "balanceinertia": "false",
    "inertiafromgeom": "false",
    "angle": "radian",
}


def import_mujoco():
    try:
        import mujoco
    except ImportError:
        raise SeaArmError(
            "sea-arm validate needs MuJoCo, a development dependency: "
            "pip install -e '.[dev]' (or make setup)"
        ) from None
    return mujoco


class MujocoArm:
    """A URDF in MuJoCo with named access to joint positions, velocities and parameters.

    Args:
        urdf_path: the URDF, as PyBullet and Pinocchio load it.
        gravity_m_per_s2: standard gravity along -z [m/s^2].
    """

    def __init__(self, urdf_path: str | Path, gravity_m_per_s2: float = 9.81):
        mujoco = self.mujoco = import_mujoco()
        robot = ET.parse(urdf_path).getroot()
        for material in robot.findall("material"):
            robot.remove(material)
        for link in robot.iter("link"):  # contacts are off: no geometry is needed (meshes)
            for element in link.findall("visual") + link.findall("collision"):
                link.remove(element)
        extension = ET.Element("mujoco")
        ET.SubElement(extension, "compiler", COMPILER)
        robot.insert(0, extension)
        self.model = mujoco.MjModel.from_xml_string(ET.tostring(robot, encoding="unicode"))
        opt = self.model.opt
        opt.timestep = REFERENCE_TIMESTEP_S
        opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
        opt.gravity[:] = (0.0, 0.0, -gravity_m_per_s2)
        opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        self.data = mujoco.MjData(self.model)

    # --- names -> addresses -------------------------------------------------------------------

    def _joint(self, name: str) -> int:
        j = self.mujoco.mj_name2id(self.model, self.mujoco.mjtObj.mjOBJ_JOINT, name)
        if j < 0:
            raise SeaArmError(f"MuJoCo model has no joint '{name}'")
        return j

    def dof(self, name: str) -> int:
        return int(self.model.jnt_dofadr[self._joint(name)])

    def qpos_index(self, name: str) -> int:
        return int(self.model.jnt_qposadr[self._joint(name)])

    def body(self, name: str) -> int:
        b = self.mujoco.mj_name2id(self.model, self.mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise SeaArmError(f"MuJoCo model has no body '{name}'")
        return b

    # --- parameters -----------------------------------------------------------------------------

    def set_armature(self, name: str, inertia_kg_m2: float) -> None:
        self.model.dof_armature[self.dof(name)] = inertia_kg_m2

    def set_spring(
        self, name: str, stiffness_nm_per_rad: float, damping: float, rest_rad: float = 0.0
    ) -> None:
        """Native joint stiffness about ``rest_rad`` and viscous damping [N m s/rad]."""
        j = self._joint(name)
        self.model.jnt_stiffness[j] = stiffness_nm_per_rad
        self.model.qpos_spring[self.qpos_index(name)] = rest_rad
        self.model.dof_damping[self.dof(name)] = damping

    # --- state and dynamics ---------------------------------------------------------------------

    def set_state(self, positions: dict[str, float], velocities: dict[str, float] | None = None):
        mujoco = self.mujoco
        mujoco.mj_resetData(self.model, self.data)
        for name, value in positions.items():
            self.data.qpos[self.qpos_index(name)] = value
        for name, value in (velocities or {}).items():
            self.data.qvel[self.dof(name)] = value
        mujoco.mj_forward(self.model, self.data)

    def positions(self, names: list[str]) -> np.ndarray:
        return np.array([self.data.qpos[self.qpos_index(n)] for n in names])

    def gravity(self, names: list[str]) -> np.ndarray:
        """Generalised gravity at the current positions, zero velocity [N m] (``qfrc_bias``)."""
        self.data.qvel[:] = 0.0
        self.mujoco.mj_forward(self.model, self.data)
        return np.array([self.data.qfrc_bias[self.dof(n)] for n in names])

    def mass_matrix(self, names: list[str]) -> np.ndarray:
        """Joint-space inertia with armature at the current positions [kg m^2], rows and
        columns in ``names`` order."""
        mujoco = self.mujoco
        mujoco.mj_forward(self.model, self.data)
        full = np.zeros((self.model.nv, self.model.nv))
        mujoco.mj_fullM(self.model, self.data, full)
        dofs = [self.dof(n) for n in names]
        return full[np.ix_(dofs, dofs)]

    def step(self) -> None:
        self.mujoco.mj_step(self.model, self.data)
