"""Reflected rotor inertia with armature semantics in PyBullet.

A gearmotor's rotor, geared down by N, adds :math:`J_m = N^2 J_{rotor}` to the inertia of its own
joint coordinate and nothing else (MuJoCo's ``armature``; Pinocchio's ``model.armature``):

.. math:: (M(q) + \\mathrm{diag}(J_m))\\,\\ddot q + C(q, \\dot q)\\dot q + g(q) = \\tau

A URDF cannot say this: an inertia put on a link turns with every joint upstream of it, so the
upstream joints carry inertia a real servo does not give them (at the arm's zero pose the
shoulder spring's inertia was 30 % too high, up to 25x at other poses).

:class:`RotorArmature` gives each servo joint a flywheel of inertia :math:`J_m` on a separate,
fixed-base PyBullet body (no collision shapes, centre of mass on its axis, far below the scene)
and ties the flywheel to the joint by a ``JOINT_GEAR`` constraint (ratio 1, velocity level, no
position correction). The constraint's impulse acts on the joint coordinate only, between the
joint's parent and child links, so the joint's effective inertia is :math:`M_{jj} + J_m` and no
other entry of the mass matrix changes. The flywheel's angle is meaningless (it drifts); only its
velocity, equal to the joint's, matters. ``sea-arm validate`` measures the resulting joint-space
mass matrix from impulse responses against MuJoCo's with ``dof_armature``.

A joint with no movable joint between it and the fixed base (the shoulder's first servo, the
bench's motor) is the exception: its child link turns with that joint alone, so an inertia about
the joint's axis added to that link *is* armature, exactly (:meth:`RotorArmature.is_root`). Such
joints carry :math:`J_m` on their child link, no flywheel: a geared flywheel costs the step about
as much as the arm's own dynamics, and the root joint's disc costs nothing.

The other links carrying a servo joint's child (an SEA hub, a rigid joint's horn) keep their own
small, true inertia. With the armature elsewhere, a torque on an SEA's motor joint would
accelerate the bare hub to hundreds of rad/s before the constraint solve; PyBullet clamps joint
speeds at ``maxJointVelocity`` (100 rad/s by default) before solving, so it is raised for those
joints.
"""

from __future__ import annotations

import math

import pybullet as pb

FLYWHEEL_MASS_KG = 1.0e-3  # a PyBullet link needs a mass; its centre of mass is on its axis
FLYWHEEL_DEPTH_M = -20.0  # where the flywheel body sits, out of every scene [m]
MAX_JOINT_VELOCITY_RAD_S = 1.0e5  # PyBullet's pre-solve speed clamp, opened for geared joints
GEAR_MAX_FORCE_NM = 1.0e5  # the gear constraint never saturates [N m]
# PyBullet's iterative solver stops once its residual is below this; the default (1e-7) leaves
# the geared joints' inertia 1.4 % off at some poses, 1e-12 brings it to 3e-5, at no measurable
# cost. It is a setting of the whole client: SeaRobot sets it when it adds flywheels.
SOLVER_RESIDUAL_THRESHOLD = 1.0e-12


class RotorArmature:
    """Flywheels geared to joints of ``body_id`` in ``client_id``.

    Args:
        client_id: PyBullet physics client.
        body_id: the robot.
        joint_indices: PyBullet joint index of each joint given an armature (revolute).
        inertias_kg_m2: the reflected rotor inertia :math:`J_m` of each [kg m^2].
        link_inertias: the links' own inertia diagonals, saved by an earlier ``RotorArmature`` on
            the same body (by link index), to restore them later.

    Root joints (:meth:`is_root`) carry their armature on their child link (``hub_joints``);
    the others are geared to a flywheel (``geared_joints``).
    """

    def __init__(
        self,
        client_id: int,
        body_id: int,
        joint_indices: list[int],
        inertias_kg_m2: list[float],
        link_inertias: dict[int, tuple[float, float, float]] | None = None,
    ):
        if len(joint_indices) != len(inertias_kg_m2):
            raise ValueError("RotorArmature: one inertia per joint")
        self.client_id, self.body_id = client_id, body_id
        self.joint_indices = list(joint_indices)
        self.hub_joints = [j for j in self.joint_indices if self.is_root(j)]
        self.geared_joints = [j for j in self.joint_indices if j not in self.hub_joints]
        self.flywheel_id: int | None = None
        self.constraints: list[int] = []
        # the links' own inertia diagonals (the URDF's, after the plant's factors), by link
        self._link_inertias: dict[int, tuple[float, float, float]] = dict(link_inertias or {})
        if not self.geared_joints:
            self.set_inertias(inertias_kg_m2)
            return
        cid, n = client_id, len(self.geared_joints)
        pb.setPhysicsEngineParameter(
            solverResidualThreshold=SOLVER_RESIDUAL_THRESHOLD, physicsClientId=cid
        )
        self.flywheel_id = pb.createMultiBody(
            baseMass=0.0,
            basePosition=(0.0, 0.0, FLYWHEEL_DEPTH_M),
            linkMasses=[FLYWHEEL_MASS_KG] * n,
            linkCollisionShapeIndices=[-1] * n,
            linkVisualShapeIndices=[-1] * n,
            linkPositions=[(0.0, 0.0, 0.0)] * n,
            linkOrientations=[(0.0, 0.0, 0.0, 1.0)] * n,
            linkInertialFramePositions=[(0.0, 0.0, 0.0)] * n,
            linkInertialFrameOrientations=[(0.0, 0.0, 0.0, 1.0)] * n,
            linkParentIndices=[0] * n,
            linkJointTypes=[pb.JOINT_REVOLUTE] * n,
            linkJointAxis=[(0.0, 0.0, 1.0)] * n,
            physicsClientId=cid,
        )
        fly = self.flywheel_id
        pb.setJointMotorControlArray(
            fly, list(range(n)), pb.VELOCITY_CONTROL, forces=[0.0] * n, physicsClientId=cid
        )
        for joint in self.geared_joints:
            pb.changeDynamics(
                body_id, joint, maxJointVelocity=MAX_JOINT_VELOCITY_RAD_S, physicsClientId=cid
            )
        self._create_constraints()
        self.set_inertias(inertias_kg_m2)

    def _create_constraints(self) -> None:
        cid, fly = self.client_id, self.flywheel_id
        for k, joint in enumerate(self.geared_joints):
            constraint = pb.createConstraint(
                self.body_id,
                joint,
                fly,
                k,
                pb.JOINT_GEAR,
                (0.0, 0.0, 1.0),
                (0.0, 0.0, 0.0),
                (0.0, 0.0, 0.0),
                physicsClientId=cid,
            )
            # gearRatio -1: flywheel speed = joint speed; erp 0: velocities only
            pb.changeConstraint(
                constraint, gearRatio=-1.0, maxForce=GEAR_MAX_FORCE_NM, erp=0.0, physicsClientId=cid
            )
            self.constraints.append(constraint)

    def is_root(self, joint_index: int) -> bool:
        """Whether an inertia on ``joint_index``'s child link about the joint axis is armature:
        only fixed joints lie between the joint and the (fixed) base, and the axis is one of the
        axes of the child's inertial frame (where a diagonal can express the disc)."""
        cid, body = self.client_id, self.body_id
        info = pb.getJointInfo(body, joint_index, physicsClientId=cid)
        parent = info[16]
        while parent != -1:
            parent_info = pb.getJointInfo(body, parent, physicsClientId=cid)
            if parent_info[2] != pb.JOINT_FIXED:
                return False
            parent = parent_info[16]
        return max(abs(a) for a in self._axis_in_inertial_frame(joint_index)) > 1.0 - 1e-9

    def _axis_in_inertial_frame(self, link_index: int) -> list[float]:
        cid, body = self.client_id, self.body_id
        orientation = pb.getDynamicsInfo(body, link_index, physicsClientId=cid)[4]
        axis_link = pb.getJointInfo(body, link_index, physicsClientId=cid)[13]
        norm = math.sqrt(sum(a * a for a in axis_link))  # a URDF axis need not be a unit vector
        rot = pb.getMatrixFromQuaternion(orientation)  # inertial frame -> link frame, row-major
        return [sum(rot[3 * r + c] * axis_link[r] for r in range(3)) / norm for c in range(3)]

    def set_inertias(self, inertias_kg_m2: list[float]) -> None:
        """Change every joint's armature [kg m^2] (a reconfigured world reuses the body)."""
        if len(inertias_kg_m2) != len(self.joint_indices):
            raise ValueError("RotorArmature: one inertia per joint")
        for inertia in inertias_kg_m2:
            if not inertia > 0.0:
                raise ValueError(f"RotorArmature: inertia {inertia} kg m^2 must be > 0")
        by_joint = dict(zip(self.joint_indices, inertias_kg_m2, strict=True))
        for joint in self.hub_joints:
            self.set_link_armature(joint, by_joint[joint])
        self.inertias_kg_m2 = list(inertias_kg_m2)
        if self.flywheel_id is None:
            return
        for k, joint in enumerate(self.geared_joints):
            inertia = by_joint[joint]
            pb.changeDynamics(
                self.flywheel_id,
                k,
                localInertiaDiagonal=(inertia / 2.0, inertia / 2.0, inertia),
                linearDamping=0.0,
                angularDamping=0.0,
                jointDamping=0.0,
                physicsClientId=self.client_id,
            )

    def sync(self) -> None:
        """Set each flywheel's speed to its joint's (after a joint state was reset), and start
        the constraints afresh: the solver warm-starts from their last impulses, so a reset
        world would otherwise differ from a new one in the last bits."""
        if self.flywheel_id is None:
            return
        cid = self.client_id
        states = pb.getJointStates(self.body_id, self.geared_joints, physicsClientId=cid)
        for k, state in enumerate(states):
            pb.resetJointState(self.flywheel_id, k, 0.0, state[1], physicsClientId=cid)
        for constraint in self.constraints:
            pb.removeConstraint(constraint, physicsClientId=cid)
        self.constraints = []
        self._create_constraints()

    def set_link_armature(self, link_index: int, inertia_kg_m2: float) -> None:
        """A thin disc of ``inertia_kg_m2`` about the joint axis added to its child link's own
        inertia: armature for a root joint (:meth:`is_root`), and the old way for a joint whose
        spring is locked (rigid mode). A position lock on the spring and a flywheel geared to
        the motor both act on the nearly massless hub, and PyBullet's iterative solver then
        fails to hold the lock (the spring yields by degrees); with the inertia on the hub it
        holds. The price there: the hub's inertia also turns with the joints upstream, as a
        real rotor's does not (documented in urdf/README.md)."""
        cid, body = self.client_id, self.body_id
        info = pb.getDynamicsInfo(body, link_index, physicsClientId=cid)
        original = self._link_inertias.setdefault(link_index, tuple(info[2]))
        axis = self._axis_in_inertial_frame(link_index)
        diagonal = [original[k] + 0.5 * inertia_kg_m2 * (1.0 + axis[k] * axis[k]) for k in range(3)]
        pb.changeDynamics(body, link_index, localInertiaDiagonal=diagonal, physicsClientId=cid)

    def restore_links(self, keep: set[int] = frozenset()) -> None:
        """Give every link changed by :meth:`set_link_armature` (but ``keep``) its own inertia
        (the root joints' armature too: :meth:`set_inertias` puts it back)."""
        for link, original in list(self._link_inertias.items()):
            if link in keep:
                continue
            pb.changeDynamics(
                self.body_id, link, localInertiaDiagonal=original, physicsClientId=self.client_id
            )
            del self._link_inertias[link]

    def remove(self) -> None:
        """Delete the constraints and the flywheel body, and take the root joints' armature off
        their links."""
        cid = self.client_id
        if not pb.isConnected(cid):
            return
        self.restore_links(keep=set(self._link_inertias) - set(self.hub_joints))
        for constraint in self.constraints:
            pb.removeConstraint(constraint, physicsClientId=cid)
        if self.flywheel_id is not None:
            pb.removeBody(self.flywheel_id, physicsClientId=cid)
        self.constraints, self.flywheel_id = [], None
