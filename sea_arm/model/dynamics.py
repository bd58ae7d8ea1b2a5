"""The robot's kinematic model and its one joint map, by name, for PyBullet and Pinocchio.

PyBullet numbers joints in file order and counts fixed joints; Pinocchio numbers depth-first and
folds fixed joints into frames. Everything here maps by joint *name*, never by index.

SEA naming contract (see ``urdf/generate.py``): an SEA ``J`` is the revolute pair ``J_motor``
then ``J_spring``; every other revolute joint is a rigid servo joint.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ModelError

MOTOR_SUFFIX, SPRING_SUFFIX = "_motor", "_spring"
LIMIT_UNSET_RAD = 1.0e6  # Pinocchio's limits of a joint without <limit> are huge, not infinite


@dataclass(frozen=True)
class SeaJoint:
    """An SEA: servo output joint ``motor`` in series with spring joint ``spring``."""

    name: str
    motor: str
    spring: str


class RobotModel:
    """Pinocchio model of a URDF plus the SEA / rigid-servo structure read from joint names.

    Attributes:
        seas: SEA joints in URDF order.
        rigid: names of the rigid servo joints in URDF order.
        servo_joints: every joint a servo drives (SEA motors by SEA name, rigid joints by name),
            as ``{servo name: URDF joint name}``.
        dof_names: Pinocchio's movable joint names, in its velocity order.
    """

    def __init__(self, urdf_path: str | Path, xml: str | None = None):
        """``urdf_path``: the URDF file; or, with ``xml`` (the URDF's text), its name only."""
        self.urdf_path = Path(urdf_path)
        # the grasp frame of the metrics and the IK (a robot description sets its own)
        self.hand_frame = "palm"
        self.hand_link, self.palm_m = "palm", (0.0, 0.0, 0.0)
        if xml is None and not self.urdf_path.is_file():
            raise ModelError(f"URDF {self.urdf_path} does not exist")
        try:
            if xml is None:
                self.model = pin.buildModelFromUrdf(str(self.urdf_path))
            else:
                self.model = pin.buildModelFromXML(xml)
        except (RuntimeError, ValueError) as err:
            raise ModelError(f"{self.urdf_path} is not a valid URDF: {err}") from None
        self.data = self.model.createData()
        self.dof_names = [self.model.names[j] for j in range(1, self.model.njoints)]
        for j in range(1, self.model.njoints):
            if self.model.joints[j].nv != 1:
                raise ModelError(f"joint {self.model.names[j]}: only 1-DOF joints are supported")
        self.v_index = {
            name: self.model.joints[self.model.getJointId(name)].idx_v for name in self.dof_names
        }
        self.seas, self.rigid = self._read_structure()
        self.seas_by_name = {s.name: s for s in self.seas}
        self.servo_joints = {s.name: s.motor for s in self.seas}
        self.servo_joints.update({name: name for name in self.rigid})
        limits = zip(self.model.lowerPositionLimit, self.model.upperPositionLimit, strict=True)
        self.position_limits = dict(zip(self.dof_names, limits, strict=True))

    def _read_structure(self) -> tuple[list[SeaJoint], list[str]]:
        names = set(self.dof_names)
        seas, rigid = [], []
        for name in self.dof_names:
            if name.endswith(MOTOR_SUFFIX):
                base = name[: -len(MOTOR_SUFFIX)]
                spring = base + SPRING_SUFFIX
                if spring not in names:
                    raise ModelError(
                        f"SEA joint '{name}' has no '{spring}' partner: an SEA is "
                        f"'{base}{MOTOR_SUFFIX}' followed by '{spring}'"
                    )
                parent = self.model.parents[self.model.getJointId(spring)]
                if self.model.names[parent] != name:
                    raise ModelError(f"SEA joint '{spring}' must be the child of '{name}'")
                seas.append(SeaJoint(base, name, spring))
            elif name.endswith(SPRING_SUFFIX):
                if name[: -len(SPRING_SUFFIX)] + MOTOR_SUFFIX not in names:
                    raise ModelError(
                        f"spring joint '{name}' has no "
                        f"'{name[: -len(SPRING_SUFFIX)]}{MOTOR_SUFFIX}' partner"
                    )
            else:
                rigid.append(name)
        return seas, rigid

    # --- configuration vectors -----------------------------------------------------------------

    def q_from_dict(self, positions: dict[str, float]) -> np.ndarray:
        """Pinocchio configuration from ``{joint name: angle [rad]}`` (missing joints at 0)."""
        q = np.zeros(self.model.nq)
        for name, value in positions.items():
            q[self.v_index[name]] = value
        return q

    def sample_configurations(
        self, count: int, rng: np.random.Generator, unlimited_rad: float = np.pi
    ) -> np.ndarray:
        """``count`` x nq configurations drawn uniformly within every joint's limits [rad] (a
        joint without finite limits within +-``unlimited_rad``)."""
        lower, upper = self.model.lowerPositionLimit, self.model.upperPositionLimit
        limited = (np.abs(lower) < LIMIT_UNSET_RAD) & (np.abs(upper) < LIMIT_UNSET_RAD)
        lower = np.where(limited, lower, -unlimited_rad)
        upper = np.where(limited, upper, unlimited_rad)
        return rng.uniform(lower, upper, size=(count, self.model.nq))

    def largest_inertias(self, poses: int = 32, seed: int = 0) -> np.ndarray:
        """The largest magnitude of each entry of M(q) over ``poses`` configurations drawn within
        the limits (:meth:`sample_configurations`) [kg m^2]."""
        sampled = self.sample_configurations(poses, np.random.default_rng(seed))
        return np.max([np.abs(self.mass_matrix(q)) for q in sampled], axis=0)

    def set_armature(self, inertias_kg_m2: dict[str, float]) -> None:
        """Reflected rotor inertia [kg m^2] on each named joint's own coordinate (Pinocchio's
        ``model.armature``, used by :meth:`rnea` and :meth:`mass_matrix`); others keep theirs."""
        armature = np.array(self.model.armature)
        for name, value in inertias_kg_m2.items():
            armature[self.v_index[name]] = value
        self.model.armature = armature

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) + diag(armature) [kg m^2], full symmetric matrix."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalised gravity torques g(q) [N m], in ``M(q) qdd + C qd + g(q) = tau``."""
        return pin.computeGeneralizedGravity(self.model, self.data, q)

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics ``M(q) a + C(q, v) v + g(q)`` [N m]."""
        return pin.rnea(self.model, self.data, q, v, a)

    def frame_jacobian_translation(self, q: np.ndarray, frame: str) -> np.ndarray:
        """3 x nv translational Jacobian of ``frame``'s origin, world-aligned axes [m/rad]."""
        if not self.model.existFrame(frame):
            raise ModelError(f"frame '{frame}' is not in {self.urdf_path.name}")
        frame_id = self.model.getFrameId(frame)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        jac = pin.getFrameJacobian(self.model, self.data, frame_id, pin.LOCAL_WORLD_ALIGNED)
        return jac[:3, :]

    def point_position(self, q: np.ndarray, frame: str, point_m) -> np.ndarray:
        """World position of ``point_m`` [m], given in ``frame``'s axes from its origin."""
        pin.forwardKinematics(self.model, self.data, q)
        placement = pin.updateFramePlacement(self.model, self.data, self.model.getFrameId(frame))
        return placement.act(np.asarray(point_m, dtype=float)).copy()

    def frame_position(self, q: np.ndarray, frame: str) -> np.ndarray:
        """World position of ``frame``'s origin [m]."""
        pin.forwardKinematics(self.model, self.data, q)  # the joints, then this frame only
        return pin.updateFramePlacement(
            self.model, self.data, self.model.getFrameId(frame)
        ).translation.copy()

    def add_point_frame(self, name: str, link: str, point_m) -> None:
        """Add the frame ``name`` at ``point_m`` [m] in ``link``'s URDF frame (same axes), e.g. a
        palm point on a hand link that has no frame of its own there."""
        if not self.model.existFrame(link):
            raise ModelError(f"link '{link}' is not in {self.urdf_path.name}")
        parent_id = self.model.getFrameId(link)
        parent = self.model.frames[parent_id]
        offset = pin.SE3(np.eye(3), np.asarray(point_m, dtype=float))
        frame = pin.Frame(name, parent.parentJoint, parent_id, parent.placement * offset,
                          pin.FrameType.OP_FRAME)  # fmt: skip
        self.model.addFrame(frame)
        self.data = self.model.createData()

    def total_mass(self) -> float:
        return float(sum(inertia.mass for inertia in self.model.inertias))


class PyBulletJointMap:
    """PyBullet joint and link indices of one body, by name."""

    def __init__(self, pb, body_id: int, client_id: int):
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        self.movable: list[str] = []
        for j in range(pb.getNumJoints(body_id, physicsClientId=client_id)):
            info = pb.getJointInfo(body_id, j, physicsClientId=client_id)
            name, kind, link = info[1].decode(), info[2], info[12].decode()
            self.joint_index[name] = j
            self.link_index[link] = j
            if kind != pb.JOINT_FIXED:
                self.movable.append(name)

    def indices(self, names) -> list[int]:
        try:
            return [self.joint_index[n] for n in names]
        except KeyError as err:
            raise ModelError(f"joint {err} is not in the PyBullet body") from None
