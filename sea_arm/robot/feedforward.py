"""The gravity feedforward: the servo goals that hold an arm reference against its own weight.

At arm angles :math:`q_a` the springs deflect under gravity until their static law balances it,
:math:`\\tau_e(\\theta_s) = -g_s(q)` (elastic law and hard stop:
:meth:`sea_arm.actuator.spring.SpringModel.deflection_for_torque`), and each servo's P loop sags by
:math:`g_m / K_{servo}` under the torque it holds. :class:`GravityFeedforward` solves the first by
fixed-point iteration on Pinocchio's gravity (one evaluation per iteration) and returns, per servo,
the goal minus the arm angle that puts the arm at :math:`q_a` (spring sag and servo sag), and the
static equilibrium's joint angles. Once a controller period it is warm-started from the period
before (:data:`FEEDFORWARD_ITERATIONS`); a reset solves it cold (:data:`EQUILIBRIUM_ITERATIONS`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

EQUILIBRIUM_ITERATIONS = 30  # fixed-point iterations for the springs' gravity deflection, cold
# Per controller period, warm-started from the last period: each iteration shrinks the error by
# about max |dg/dtheta_s| / Ks (< 0.15 on the arm), and the reference moves little in 10 ms.
FEEDFORWARD_ITERATIONS = 1


class GravityFeedforward:
    """Gravity sag of one robot's springs and servos (see the module docstring).

    Args:
        model: the robot's :class:`~sea_arm.model.RobotModel` (Pinocchio, gravity included).
        servo_names: the servo joints, in the order of every list in and out.
        stiffness_nm_per_rad: each servo's small-error holding stiffness [N m/rad].
        deflection_for_torque: each SEA's inverse static law (torque [N m] -> deflection [rad]),
            None for a locked spring, which does not deflect.
        fixed_v: velocity indices of joints no servo drives (a third-party arm's own): they
            enter the gravity model where they are measured.
    """

    def __init__(
        self,
        model,
        servo_names: list[str],
        stiffness_nm_per_rad: dict[str, float],
        deflection_for_torque: dict[str, Callable[[float], float] | None],
        fixed_v: list[int],
    ):
        self.model = model
        slot_of = {n: k for k, n in enumerate(servo_names)}
        self.q = [0.0] * model.model.nq  # the last solution: the static equilibrium
        self._servo = [
            (model.v_index[model.servo_joints[n]], stiffness_nm_per_rad[n]) for n in servo_names
        ]
        self._rigid = [(slot_of[n], model.v_index[n]) for n in model.rigid if n in slot_of]
        self._seas = [
            (slot_of[s.name], model.v_index[s.motor], model.v_index[s.spring],
             deflection_for_torque[s.name])
            for s in model.seas
        ]  # fmt: skip
        self._fixed_v = list(fixed_v)
        self.cold_start()

    def cold_start(self) -> None:
        """Forget the warm start (every spring from zero deflection): resets are repeatable."""
        self.deflection = [0.0] * len(self._seas)

    def goals(self, refs: list[float], iterations: int, measured: list[float]) -> list[float]:
        """Goal minus arm angle per servo [rad] that holds ``refs`` (arm angles in servo order
        [rad]) against gravity, warm-started from the previous solution; ``measured``: the
        latest joint readings in Pinocchio's order (for the joints no servo drives). The
        equilibrium's joint angles are left in :attr:`q`."""
        q = self.q
        deflection = self.deflection
        for v in self._fixed_v:  # the user's joints: where they are
            q[v] = measured[v]
        for _ in range(max(1, iterations)):
            for slot, v in self._rigid:
                q[v] = refs[slot]
            for i, (slot, motor_v, spring_v, _) in enumerate(self._seas):
                q[motor_v] = refs[slot] - deflection[i]
                q[spring_v] = deflection[i]
            gravity = self.model.gravity(np.array(q)).tolist()
            for i, (_, _, spring_v, inverse) in enumerate(self._seas):
                # the full static law, hard stop included; a locked spring does not deflect
                deflection[i] = inverse(-gravity[spring_v]) if inverse else 0.0
        for i, (slot, motor_v, spring_v, _) in enumerate(self._seas):
            q[motor_v] = refs[slot] - deflection[i]
            q[spring_v] = deflection[i]
        return [q[v] - refs[k] + gravity[v] / k_servo for k, (v, k_servo) in enumerate(self._servo)]
