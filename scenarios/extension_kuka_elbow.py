"""sea-arm as a PyBullet extension: a public arm URDF (KUKA iiwa, shipped with pybullet_data),
its elbow turned into an SEA, run in a plain user-written PyBullet loop with a push.

    python scenarios/extension_kuka_elbow.py

The elbow (lbr_iiwa_joint_4) gets a Dynamixel PH54-100-S500-R (24 V, Current Limit at its
continuous 25.3 N m) and the eq. 1 spring (1.77 N m/deg): the forearm's gravity load reaches
14.6 N m in the arm's range, past an MX-106's 10 N m, which the design check refuses. The other
six joints stay under the user's own PyBullet position control. A 15 N push at the flange from
t = 1 to 2 s makes the elbow yield, then it returns.
"""

import math
import os
import tempfile

import pybullet as p
import pybullet_data

from sea_arm.config import ControllerConfig
from sea_arm.robot import attach, seaify

ELBOW, BEND = "lbr_iiwa_joint_4", -1.95  # [rad]: the forearm hanging near its balance point
HOLD = {"lbr_iiwa_joint_2": 1.2}  # the user's own joints [rad]; the rest at 0
PUSH_N = 15.0  # [N] at the flange, about 5.6 N m about the elbow: over its 4.43 N m threshold

source = os.path.join(pybullet_data.getDataPath(), "kuka_iiwa", "model.urdf")
urdf = os.path.join(tempfile.mkdtemp(), "kuka_sea.urdf")
seaify(source, {ELBOW: "ph54-100-eq1"}, urdf)  # also writes kuka_sea.sea.toml

client = p.connect(p.DIRECT)
p.setGravity(0, 0, -9.81, physicsClientId=client)
p.setTimeStep(0.001, physicsClientId=client)
body = p.loadURDF(
    urdf, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client
)
index = {
    p.getJointInfo(body, j, physicsClientId=client)[1].decode(): j
    for j in range(p.getNumJoints(body, physicsClientId=client))
}
user_joints = [n for n in index if n.startswith("lbr_iiwa_joint_") and not n.startswith(ELBOW)]
for name in user_joints:  # the user's own joints, in the user's own pose
    p.resetJointState(body, index[name], HOLD.get(name, 0.0), physicsClientId=client)
flange = index["lbr_iiwa_joint_7"]

# springs and servos from kuka_sea.sea.toml; a slow yield for a 4 kg forearm: past its balance
# angle its weight soon exceeds what the servo holds
controller = ControllerConfig(compensation_gain_rad_per_s_per_nm=0.5, max_speed_fraction=0.3)
robot = attach(client, body, urdf, controller=controller)
robot.reset({ELBOW: BEND})  # the elbow at rest, its spring at the gravity deflection

for step in range(6000):
    t = step * 0.001
    p.setJointMotorControlArray(
        body,
        [index[n] for n in user_joints],
        p.POSITION_CONTROL,
        targetPositions=[HOLD.get(n, 0.0) for n in user_joints],
        forces=[500.0] * len(user_joints),
        physicsClientId=client,
    )
    if 1.0 <= t < 2.0:  # a person pushes the flange sideways
        position = p.getLinkState(body, flange, physicsClientId=client)[4]
        p.applyExternalForce(
            body, flange, (PUSH_N, 0.0, 0.0), position, p.WORLD_FRAME, physicsClientId=client
        )
    robot.step({ELBOW: BEND})  # sensors, estimator, hybrid controller, spring and servo torques
    p.stepSimulation(physicsClientId=client)
    if step % 500 == 0:
        reading = robot.last_readings[ELBOW]
        command = robot.last_commands[ELBOW]
        print(
            f"t = {t:3.1f} s  elbow {math.degrees(reading.motor_rad + reading.spring_rad):6.1f} deg"
            f"  tau_int {reading.tau_interaction_nm:+5.2f} N m"
            f"  {'compensating' if command.compensating else 'nominal'}"
        )
p.disconnect(client)
