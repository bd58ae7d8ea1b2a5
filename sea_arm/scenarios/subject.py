"""Which joint a 1-DOF experiment runs on: the bench's SEA, or one SEA of the arm (single-joint
mode, ``arm.single_joint``) with every other joint held in the zero pose, where both of the arm's
SEA axes are horizontal and gravity acts on the chosen joint as on the paper's vertical-plane arm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..catalogue.dynamixel import DYNAMIXEL
from ..config.schema import Config
from ..model.description import ROBOTS
from ..model.dynamics import RobotModel

SINGLE_JOINT_TIP = "palm"  # pushes act at the arm's distal link, the palm frame
SINE_TOP_MARGIN_DEG = 15.0  # the sine tops out this far under the joint's upper limit


@dataclass(frozen=True)
class Subject:
    joint: str  # SEA name
    tip: str | None  # link frame where pushes act (None: no pushes on this robot)
    held: tuple[str, ...]  # servo joints held at their reset angle (0)

    @property
    def spring(self) -> str:
        return f"{self.joint}_spring"

    def pose(self, angle_rad: float) -> dict[str, float]:
        """Reset pose: the subject at ``angle_rad``, every held joint at 0."""
        return {**dict.fromkeys(self.held, 0.0), self.joint: angle_rad}


def subject_of(config: Config) -> Subject:
    joint = config.arm.single_joint
    if joint:
        held = tuple(name for name in ROBOTS["arm"].servo_models if name != joint)
        return Subject(joint, SINGLE_JOINT_TIP, held)
    return Subject(config.robot, "bench_tip" if config.robot == "bench" else None, ())


def upper_limit_deg(joint: str) -> float:
    model = RobotModel(ROBOTS["arm"].urdf)
    return math.degrees(model.position_limits[f"{joint}_motor"][1])


def static_defaults(joint: str) -> dict:
    """The characterisation tests load the joint with a known torque only: gravity off, so the
    arm's own links do not add their weight to the virtual flywheel's masses."""
    return {"physics": {"gravity_m_per_s2": 0.0}}


SINE_AMPLITUDE_DEG = 45.0  # the bench scenarios' default amplitude
INERTIAL_SHARE_OF_TAU0 = 1.0 / 3.0  # the sine's peak inertial torque stays under tau0 / 3
MAX_SPEED_FRACTION = 0.8  # as on the bench


def sine_defaults(joint: str) -> dict:
    """Fit the 45 deg sine under the joint's upper limit, as the bench's sine fits under 210 deg,
    and make it the fastest whose peak inertial torque (A w^2 I, I the output inertia about the
    joint from Pinocchio's mass matrix) stays under tau0 / 3, capped at the bench's 0.8 x no-load
    speed: the whole arm on the shoulder is 49 times the bench arm's inertia, and a gravity-only
    estimate reads inertial torque as a push."""
    import pinocchio as pin

    preset = ROBOTS["arm"]
    model = RobotModel(preset.urdf)
    center = upper_limit_deg(joint) - SINE_TOP_MARGIN_DEG - SINE_AMPLITUDE_DEG
    q = model.q_from_dict({f"{joint}_motor": math.radians(center)})
    v = model.v_index[f"{joint}_spring"]
    inertia = float(pin.crba(model.model, model.data, q)[v, v])
    amplitude = math.radians(SINE_AMPLITUDE_DEG)
    omega = math.sqrt(
        INERTIAL_SHARE_OF_TAU0 * preset.default_tau0_nm[joint] / (amplitude * inertia)
    )
    no_load = DYNAMIXEL[preset.servo_models[joint]].at_supply(12.0)[1]
    fraction = min(MAX_SPEED_FRACTION, amplitude * omega / no_load)
    # a 2 s fade-in: the arm's spring modes (2.5 Hz on the shoulder) are lightly damped
    return {
        "scenario": {
            "center_deg": center,
            "speed_fraction": round(fraction, 3),
            "skip_s": 2.0,
            "duration_s": 8.0,
        }
    }


def sine_disturbed_defaults(joint: str) -> dict:
    """:func:`sine_defaults`, with the push after the fade-in."""
    out = sine_defaults(joint)
    out["scenario"].update({"push_start_s": [3.0], "duration_s": 9.0})
    return out


BENCH_PUSH_TORQUES_OVER_TAU0 = (0.45, -0.45, 1.875, -1.875)  # bench-fixed: 0.09, 0.375 N m / 0.2
BENCH_TAU0_NM = 0.2
FIXED_DEFLECTION_SHARE = 0.8  # gravity + the largest push within this share of the design range
# (below the springs' 85 % deflection guard)
# the arm's joints yield at half the bench's speed per tau0 of excess: hanging, the shoulder has
# only 45 deg of range below it, and the bench's push yields it 50 deg
FIXED_YIELD_SPEED_SHARE = 0.5


def fixed_defaults(joint: str) -> dict:
    """bench-fixed on an arm joint as on the bench, relative to the joint: the pushes are the
    bench's in units of the joint's tau0 (at the palm's lever), the compensation gain scales by
    the bench's tau0 over the joint's, halved (an excess in units of tau0 moves the reference at
    half the bench's speed), and the held angle is the highest up to 90 deg at which gravity plus
    the largest push stays inside 80 % of the spring's design range (under its deflection guard).
    A force source cannot be yielded from:
    at the bench's 90 deg the shoulder's gravity (1.27 N m) plus its push would need 2.6 N m, past
    the MX-64's 2.19 N m cap and the spring's stop."""
    from ..config.schema import SpringConfig

    preset = ROBOTS["arm"]
    model = RobotModel(preset.urdf)
    tau0 = preset.default_tau0_nm[joint]
    ks = preset.default_ks_nm_per_deg[joint] * 180.0 / math.pi
    design = math.radians(SpringConfig().design_deflection_deg)
    v = model.v_index[f"{joint}_spring"]
    zero = model.q_from_dict({})
    axis = model.frame_position(zero, f"{joint}_hub")
    lever = float(np.linalg.norm(model.frame_position(zero, SINGLE_JOINT_TIP) - axis))
    pushes = [r * tau0 for r in BENCH_PUSH_TORQUES_OVER_TAU0]
    budget = FIXED_DEFLECTION_SHARE * ks * design - max(abs(t) for t in pushes)
    reference = 0.0
    for degrees in range(90, -1, -1):
        q = model.q_from_dict({f"{joint}_motor": math.radians(degrees)})
        if abs(float(model.gravity(q)[v])) <= budget:
            reference = float(degrees)
            break
    return {
        "scenario": {
            "reference_deg": reference,
            "push_force_n": [round(t / lever, 4) for t in pushes],
        },
        "controller": {
            "compensation_gain_rad_per_s_per_nm": round(
                FIXED_YIELD_SPEED_SHARE * 5.0 * BENCH_TAU0_NM / tau0, 4
            )
        },
    }


def no_defaults(joint: str) -> dict:
    return {}


def held_joint_motion(log, subject: Subject) -> dict:
    """Largest excursion of each held joint's arm angle from its first logged value [deg]."""
    if not subject.held:
        return {}
    motion = {}
    for name in subject.held:
        arm = log[f"{name}.arm_rad"]
        motion[name] = float(np.degrees(np.abs(arm - arm[0]).max()))
    return {"held_joint_motion_deg": motion}
