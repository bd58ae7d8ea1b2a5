"""Datasheet values and robot presets.

Every number says where it comes from: ROBOTIS e-manual (datasheet), the paper (Hidalgo Pisco et
al., "Design and experimental validation of a 3D-printed torsional SEA"), or a modelling choice.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

# the servo datasheets live in catalogue.py; these names stay importable from here
from .catalogue import (  # noqa: F401
    DYNAMIXEL,
    PAPER_TORQUE_LIMIT_REGISTER,
    REGISTER_FULL_SCALE,
    RPM,
    TICKS_PER_REV,
    DynamixelDatasheet,
)

URDF_DIR = Path(__file__).resolve().parent.parent / "urdf"

PAPER_KS_NM_PER_DEG = 0.066  # measured spring stiffness (paper, section 4.1)
PAPER_DESIGN_DEFLECTION_DEG = 10.0  # paper, Table 2
PAPER_ENCODER_RESOLUTION_DEG = 0.3  # paper, section 4.1
PAPER_UPPER_LIMIT_DEG = 210.0  # paper, Fig. 8
# TPU damping, Kelvin-Voigt c = Ks x t_r: the paper gives no value (modelling choice). 8 ms gives
# the paper's spring 0.030 N m s/rad and a damping ratio of about 0.27 on the bench.
TPU_RETARDATION_TIME_S = 0.008


def servo_max_torque_nm(model: str, supply_v: float, torque_limit: int) -> float:
    """Maximum output torque of a servo [N m] at ``supply_v`` [V]: the stall torque scaled by the
    Torque Limit register (MX), or the torque of the Current Limit register's current (X, P)."""
    return DYNAMIXEL[model].torque_cap_nm(supply_v, torque_limit)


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
        # reaches 0.40 N m untouched (handshake-nominal; the inertial term on a 0.3 deg encoder;
        # earlier releases measured 0.54 N m and a false switch at 0.5 N m). Modelling choices.
        {"shoulder_pitch": 0.7, "elbow": 0.2},
        # Shoulder: eq. 1 for the MX-64 (0.7 x 2.19 N m / 10 deg); elbow: the paper's spring.
        {"shoulder_pitch": _eq1_ks("MX-64"), "elbow": PAPER_KS_NM_PER_DEG},
        # The shoulder's eq.-1 spring holds the outstretched arm at 8.3 deg of its 10 (83 %,
        # urdf/README.md): a guard at 85 % would yield to the arm's own weight (a single-joint
        # sine then switched 56 times); its guard sits at the design deflection itself.
        {"shoulder_pitch": 1.0},
    ),
}
