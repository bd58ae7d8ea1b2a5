"""Datasheet values and robot presets.

Every number says where it comes from: ROBOTIS e-manual (datasheet), the paper (Hidalgo Pisco et
al., "Design and experimental validation of a 3D-printed torsional SEA"), or a modelling choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

RPM = 2.0 * math.pi / 60.0  # [rad/s per rpm]
URDF_DIR = Path(__file__).resolve().parent.parent / "urdf"


@dataclass(frozen=True)
class DynamixelDatasheet:
    """One Dynamixel MX model (ROBOTIS e-manual, docs/en/dxl/mx/)."""

    name: str
    gear_ratio: float
    supply_v: tuple[float, ...]  # [V] datasheet operating points
    stall_torque_nm: tuple[float, ...]  # [N m] at each supply_v
    no_load_speed_rad_s: tuple[float, ...]  # [rad/s] at each supply_v
    mass_kg: float
    armature_kg_m2: float  # reflected rotor inertia; see urdf/README.md for its source

    def at_supply(self, supply_v: float) -> tuple[float, float]:
        """Stall torque [N m] and no-load speed [rad/s] at ``supply_v`` [V], linear in between."""
        volts = self.supply_v
        if not volts[0] <= supply_v <= volts[-1]:
            raise ValueError(
                f"supply {supply_v} V outside the datasheet's {volts[0]}-{volts[-1]} V"
            )
        for k in range(len(volts) - 1):
            if supply_v <= volts[k + 1]:
                w = (supply_v - volts[k]) / (volts[k + 1] - volts[k])
                stall = self.stall_torque_nm[k] + w * (
                    self.stall_torque_nm[k + 1] - self.stall_torque_nm[k]
                )
                speed = self.no_load_speed_rad_s[k] + w * (
                    self.no_load_speed_rad_s[k + 1] - self.no_load_speed_rad_s[k]
                )
                return stall, speed
        return self.stall_torque_nm[-1], self.no_load_speed_rad_s[-1]


DYNAMIXEL = {
    "MX-28": DynamixelDatasheet(
        "MX-28",
        193.0,
        (11.1, 12.0, 14.8),
        (2.3, 2.5, 3.1),
        (50 * RPM, 55 * RPM, 67 * RPM),
        0.077,
        0.004,
    ),
    "MX-64": DynamixelDatasheet(
        "MX-64",
        200.0,
        (11.1, 12.0, 14.8),
        (5.5, 6.0, 7.3),
        (58 * RPM, 63 * RPM, 78 * RPM),
        0.135,
        0.012,
    ),
    "MX-106": DynamixelDatasheet(
        "MX-106",
        225.0,
        (11.1, 12.0, 14.8),
        (8.0, 8.4, 10.0),
        (41 * RPM, 45 * RPM, 55 * RPM),
        0.153,
        0.0266,
    ),
}

TICKS_PER_REV = 4096  # MX 12-bit contactless absorbed encoder (e-manual): 0.088 deg/count
REGISTER_FULL_SCALE = 1023  # Torque Limit and PID output full scale, protocol 1.0 (e-manual)

# Calibration: the paper's load test (section 3.1) found T_max = 0.64 / 0.7 = 0.914 N m, well below
# the MX-28's 2.5 N m stall torque at 12 V. We reproduce it with the Torque Limit register:
# 374 / 1023 * 2.5 N m = 0.914 N m. The same register value is used for every servo of the family.
PAPER_TORQUE_LIMIT_REGISTER = 374
PAPER_KS_NM_PER_DEG = 0.066  # measured spring stiffness (paper, section 4.1)
PAPER_DESIGN_DEFLECTION_DEG = 10.0  # paper, Table 2
PAPER_ENCODER_RESOLUTION_DEG = 0.3  # paper, section 4.1
PAPER_UPPER_LIMIT_DEG = 210.0  # paper, Fig. 8
# TPU damping, Kelvin-Voigt c = Ks x t_r: the paper gives no value (modelling choice). 8 ms gives
# the paper's spring 0.030 N m s/rad and a damping ratio of about 0.27 on the bench.
TPU_RETARDATION_TIME_S = 0.008


def servo_max_torque_nm(model: str, supply_v: float, torque_limit: int) -> float:
    """Maximum output torque of a servo [N m]: stall torque scaled by the Torque Limit register."""
    stall, _ = DYNAMIXEL[model].at_supply(supply_v)
    return stall * torque_limit / REGISTER_FULL_SCALE


def eq1_stiffness_nm_per_deg(max_torque_nm: float, deflection_deg: float = 10.0) -> float:
    """Target spring stiffness from the paper's eq. 1: Kd = 0.7 T_max / 10 deg [N m/deg]."""
    return 0.7 * max_torque_nm / deflection_deg


@dataclass(frozen=True)
class RobotPreset:
    """A URDF and the servo model of each of its servo joints, by joint name."""

    name: str
    urdf: Path
    servo_models: dict[str, str]  # SEA name or rigid joint name -> Dynamixel model
    default_tau0_nm: dict[str, float]  # SEA name -> torque threshold [N m] (modelling choice)
    default_ks_nm_per_deg: dict[str, float]  # SEA name -> spring stiffness [N m/deg]
    # SEA name -> deflection-guard share of the design deflection, where not SpringConfig's 85 %
    guard_fraction: dict[str, float] = field(default_factory=dict)


def _eq1_ks(model: str) -> float:
    return round(
        eq1_stiffness_nm_per_deg(servo_max_torque_nm(model, 12.0, PAPER_TORQUE_LIMIT_REGISTER)), 4
    )


ROBOTS = {
    "bench": RobotPreset(
        "bench",
        URDF_DIR / "sea_bench.urdf",
        {"bench": "MX-28"},
        # 0.2 N m: about a third of the 0.64 N m design torque, well above one encoder count
        # (0.066 N m/deg x 0.3 deg = 0.02 N m). The paper gives no value.
        {"bench": 0.2},
        {"bench": PAPER_KS_NM_PER_DEG},
    ),
    "rig": RobotPreset(
        "rig",
        URDF_DIR / "sea_rig.urdf",
        {"rig": "MX-28"},
        {"rig": 0.2},
        {"rig": PAPER_KS_NM_PER_DEG},
    ),
    "arm": RobotPreset(
        "arm",
        URDF_DIR / "social_arm.urdf",
        {
            "shoulder_pitch": "MX-64",
            "shoulder_roll": "MX-64",
            "upper_arm_yaw": "MX-28",
            "elbow": "MX-28",
        },
        # Thresholds: the elbow 0.2 N m, about 0.9 N at the palm; the shoulder 0.7 N m, about
        # 1.6 N at the palm of the outstretched arm. The shoulder's estimate at gesture speed
        # reaches 0.54 N m untouched (the inertial term on a 0.3 deg encoder), so 0.5 N m gave
        # a false switch in the handshake. Modelling choices.
        {"shoulder_pitch": 0.7, "elbow": 0.2},
        # Shoulder: eq. 1 for the MX-64 (0.7 x 2.19 N m / 10 deg); elbow: the paper's spring.
        {"shoulder_pitch": _eq1_ks("MX-64"), "elbow": PAPER_KS_NM_PER_DEG},
        # The shoulder's eq.-1 spring holds the outstretched arm at 8.3 deg of its 10 (83 %,
        # urdf/README.md): a guard at 85 % would yield to the arm's own weight (a single-joint
        # sine then switched 56 times); its guard sits at the design deflection itself.
        {"shoulder_pitch": 1.0},
    ),
}
