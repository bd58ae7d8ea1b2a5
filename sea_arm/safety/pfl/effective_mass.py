"""The robot's effective mass at a contact point along a direction, in three limits.

A point :math:`p` of the arm hit along the unit direction :math:`u` has the effective mass of
its operational-space inertia (Khatib 1995):

.. math:: m_{eff}(p, u) = \\frac{1}{u^T J_p M^{-1} J_p^T u}

with :math:`J_p` the point's 3 x n translational Jacobian over the *free* joint coordinates and
:math:`M` the joint-space inertia over those coordinates, each servo's reflected rotor inertia
:math:`J_m` on its own joint's diagonal (``model.armature``). An impact is short: neither the
springs nor the servos' position loops (nor gravity) build up a torque during it, so every joint
that is not rigidly held counts as free. The three limits, in the model's joints (each SEA is
``J_motor`` (servo output, armature :math:`J_m`) -> ``J_hub`` -> ``J_spring`` -> link):

- ``sea``, *springs decoupling the motor side* (impact shorter than the spring mode): all
  joints free, the springs without stiffness. Both SEA joints turn about the same axis and are
  upstream of the contact, so the contact's generalised force on ``J_motor`` equals that on
  ``J_spring``: in the coordinates (output angle, motor angle) the motor coordinate receives
  none, and is driven only through the 20 g hub's own inertia. The rotor's :math:`J_m` therefore
  does not take part. (Locking the motor joints instead gives the same masses to 1e-4, and ten
  times the SEA motors' :math:`J_m` changes them by less than that: ``tests/test_pfl.py``.)
  The rigid servo joints (shoulder roll, upper-arm yaw) stay free with their :math:`J_m`: a
  back-driven gearbox turns its rotor.
- ``locked``, *springs locked* (a rigid SEA; the rigid arm with the same servos and links): the
  spring joints are held, each SEA's motor joint is free with its :math:`J_m`.
- ``rigid_sim``, *the rigid arm as sea-arm simulates it* (``controller.mode=rigid``): springs
  locked, and each SEA servo's :math:`J_m` carried by its hub link as a disc (PyBullet's solver
  cannot hold a spring lock next to a geared flywheel, :mod:`sea_arm.actuator.armature`), so it also
  turns with the joints upstream: the baseline whose simulated contact forces we compare.

Holding coordinates can only raise an effective mass (the constrained inverse inertia
:math:`P(P^TMP)^{-1}P^T \\preceq M^{-1}`), so ``sea`` <= ``locked`` at every point and direction;
``rigid_sim`` differs from ``locked`` both ways (the hub disc adds inertia upstream, and its
coupling to the upstream joints has a cross term).

The masses are the hardware's: ``plant.mass_scale`` and ``plant.payload_kg`` (a point mass at
the palm) as the simulation applies them.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ...catalogue.dynamixel import DYNAMIXEL
from ...model.dynamics import RobotModel
from ...world.simulation import payload_link

LIMITS = ("sea", "locked", "rigid_sim")
LIMIT_LABELS = {
    "sea": "SEA (springs decouple the motor side)",
    "locked": "springs locked (rigid SEA / rigid arm)",
    "rigid_sim": "rigid arm as simulated (J_m on the hub link)",
}
# below this u^T Lambda^-1 u [1/kg] a point cannot move along u: its effective mass is taken as
# infinite. Past 1e6 kg round-off decides the digits, and every body region's reduced mass is its
# own m_H within 4e-5 (the chest's 40 kg) either way.
MOBILITY_FLOOR_PER_KG = 1.0e-6


def reflected_inertias(model: RobotModel, config) -> dict[str, float]:
    """Each servo's reflected rotor inertia [kg m^2] by URDF joint (its datasheet armature)."""
    return {
        model.servo_joints[name]: DYNAMIXEL[servo.model].armature_kg_m2
        for name, servo in config.servos.items()
        if name in model.servo_joints
    }


def effective_mass_along(mobility: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """:math:`1 / (u^T \\Lambda^{-1} u)` [kg] of ``(k, 3, 3)`` inverse inertias along ``(k, 3)``
    unit directions; ``inf`` where the point cannot move along ``u``."""
    along = np.einsum("ki,kij,kj->k", directions, mobility, directions)
    out = np.full(along.shape, np.inf)
    movable = along > MOBILITY_FLOOR_PER_KG
    out[movable] = 1.0 / along[movable]
    return out


def largest_effective_mass(mobility: np.ndarray) -> np.ndarray:
    """The largest effective mass over all directions [kg] (1 / the smallest eigenvalue of
    :math:`\\Lambda^{-1}`; ``inf`` where some direction is immovable), per ``(k, 3, 3)``."""
    smallest = np.linalg.eigvalsh(mobility)[:, 0]
    out = np.full(smallest.shape, np.inf)
    movable = smallest > MOBILITY_FLOOR_PER_KG
    out[movable] = 1.0 / smallest[movable]
    return out


class ContactInertia:
    """The arm's inverse operational-space inertia at its points, in :data:`LIMITS`.

    Args:
        model: the robot (joint names, URDF); its Pinocchio model is copied, not changed.
        armature_kg_m2: reflected rotor inertia by URDF joint name [kg m^2]
            (:func:`reflected_inertias`).
        mass_scale: every link's mass and inertia x this (``plant.mass_scale``) [-].
        payload_kg: a point mass at ``payload_frame`` (``plant.payload_kg``) [kg].
    """

    def __init__(
        self,
        model: RobotModel,
        armature_kg_m2: dict[str, float],
        mass_scale: float = 1.0,
        payload_kg: float = 0.0,
        payload_frame: str = "palm",
    ):
        self.robot = model
        base = model.model.copy()
        for j in range(1, base.njoints):
            inertia = base.inertias[j]
            base.inertias[j] = pin.Inertia(
                inertia.mass * mass_scale, inertia.lever, inertia.inertia * mass_scale
            )
        if payload_kg > 0.0:
            frame = base.frames[base.getFrameId(payload_frame)]
            point = pin.Inertia(payload_kg, frame.placement.translation, np.zeros((3, 3)))
            base.inertias[frame.parentJoint] = base.inertias[frame.parentJoint] + point
        armature = np.zeros(base.nv)
        for name, value in armature_kg_m2.items():
            armature[model.v_index[name]] = value
        base.armature = armature
        self.model, self.data = base, base.createData()
        # the simulated rigid baseline: each SEA's J_m as a disc on its hub, not armature
        simulated = base.copy()
        sim_armature = armature.copy()
        axis_data = base.createData()
        pin.forwardKinematics(base, axis_data, pin.neutral(base))
        for sea in model.seas:
            joint = base.getJointId(sea.motor)
            axis = np.asarray(axis_data.joints[joint].S).reshape(6, -1)[3:, 0]
            inertia_kg_m2 = armature[model.v_index[sea.motor]]
            hub = simulated.inertias[joint]
            disc = 0.5 * inertia_kg_m2 * (np.eye(3) + np.outer(axis, axis))
            simulated.inertias[joint] = pin.Inertia(hub.mass, hub.lever, hub.inertia + disc)
            sim_armature[model.v_index[sea.motor]] = 0.0
        simulated.armature = sim_armature
        self.simulated, self.simulated_data = simulated, simulated.createData()
        springs = {model.v_index[s.spring] for s in model.seas}
        every = list(range(base.nv))
        self.free = {
            "sea": every,
            "locked": [v for v in every if v not in springs],
            "rigid_sim": [v for v in every if v not in springs],
        }
        self._frame_ids: dict[str, int] = {}
        self._inverse: dict[str, np.ndarray] = {}

    @classmethod
    def from_config(cls, model: RobotModel, config) -> ContactInertia:
        """The arm of a run's configuration: its servos' armature and its plant's masses."""
        return cls(
            model,
            reflected_inertias(model, config),
            config.plant.mass_scale,
            config.plant.payload_kg,
            payload_link(config.robot),
        )

    def frame_id(self, link: str) -> int:
        if link not in self._frame_ids:
            if not self.model.existFrame(link):
                raise KeyError(f"link '{link}' is not in {self.robot.urdf_path.name}")
            self._frame_ids[link] = self.model.getFrameId(link)
        return self._frame_ids[link]

    def update(self, q: np.ndarray) -> None:
        """Kinematics, Jacobians and each limit's inverse joint-space inertia at ``q``."""
        for limit, (model, data) in (
            ("sea", (self.model, self.data)),
            ("rigid_sim", (self.simulated, self.simulated_data)),
        ):
            upper = pin.crba(model, data, q)
            M = np.triu(upper) + np.triu(upper, 1).T
            if limit == "sea":
                self._inverse["sea"] = np.linalg.inv(M)
                free = self.free["locked"]
                self._inverse["locked"] = np.linalg.inv(M[np.ix_(free, free)])
            else:
                free = self.free["rigid_sim"]
                self._inverse["rigid_sim"] = np.linalg.inv(M[np.ix_(free, free)])
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)

    def update_limit(self, q: np.ndarray, limit: str) -> None:
        """:meth:`update` for one limit only: the kinematics, the Jacobians and ``limit``'s
        inverse inertia (the others are left as they were)."""
        model, data = (
            (self.simulated, self.simulated_data)
            if limit == "rigid_sim"
            else (self.model, self.data)
        )
        upper = pin.crba(model, data, q)
        M = np.triu(upper) + np.triu(upper, 1).T
        free = self.free[limit]
        self._inverse[limit] = np.linalg.inv(M if len(free) == len(M) else M[np.ix_(free, free)])
        pin.computeJointJacobians(self.model, self.data, q)

    def inverse_inertia(self, limit: str) -> np.ndarray:
        """The inverse joint-space inertia over ``limit``'s free coordinates [1/(kg m^2)]
        (after :meth:`update`; rows in ``self.free[limit]`` order)."""
        return self._inverse[limit]

    def in_joint_frame(self, link: str, points_in_link) -> tuple[int, np.ndarray]:
        """The Pinocchio joint that carries ``link``, and ``(k, 3)`` points given in the link's
        URDF frame [m] expressed in that joint's frame."""
        frame = self.model.frames[self.frame_id(link)]
        points = np.atleast_2d(np.asarray(points_in_link, dtype=float))
        placement = frame.placement
        return frame.parentJoint, points @ placement.rotation.T + placement.translation

    def joint_point_jacobians(self, joint: int, points_in_joint: np.ndarray):
        """World positions ``(k, 3)`` [m] and translational Jacobians ``(k, 3, nv)`` [m/rad] of
        points fixed in ``joint``'s frame (after :meth:`update`)."""
        placement = self.data.oMi[joint]
        lever = points_in_joint @ placement.rotation.T  # p - o, world axes
        jac = pin.getJointJacobian(self.model, self.data, joint, pin.LOCAL_WORLD_ALIGNED)
        linear, angular = jac[:3], jac[3:]
        # v_p = v_o + w x (p - o), column by column
        rx, ry, rz = lever[:, 0, None], lever[:, 1, None], lever[:, 2, None]
        wx, wy, wz = angular
        cross = np.stack([wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx], axis=1)
        return lever + placement.translation, linear[None, :, :] + cross

    def point_jacobians(self, link: str, points_in_link):
        """World positions ``(k, 3)`` [m] and translational Jacobians ``(k, 3, nv)`` [m/rad] of
        points fixed in ``link``'s URDF frame [m] (after :meth:`update`)."""
        return self.joint_point_jacobians(*self.in_joint_frame(link, points_in_link))

    def mobility(self, jacobians: np.ndarray, limit: str) -> np.ndarray:
        """Inverse operational-space inertias :math:`J M^{-1} J^T` ``(k, 3, 3)`` [1/kg] of
        points with ``jacobians`` (``(k, 3, nv)``), in ``limit``."""
        reduced = jacobians[:, :, self.free[limit]]
        return (reduced @ self._inverse[limit]) @ reduced.transpose(0, 2, 1)

    def effective_mass(
        self, q: np.ndarray, link: str, point_in_link, direction, limit: str = "sea"
    ) -> float:
        """Effective mass [kg] of one point of ``link`` (in its URDF frame [m]) along the world
        ``direction`` (normalised here), in ``limit``."""
        self.update(q)
        _, jacobians = self.point_jacobians(link, np.asarray(point_in_link, dtype=float))
        u = np.asarray(direction, dtype=float)
        u = u / np.linalg.norm(u)
        return float(effective_mass_along(self.mobility(jacobians, limit), u[None, :])[0])
