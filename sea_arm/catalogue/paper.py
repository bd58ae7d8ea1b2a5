"""The paper's numbers and its eq. 1.

Every number says where it comes from: the paper (Hidalgo Pisco et al., "Design and experimental
validation of a 3D-printed torsional SEA"), a ROBOTIS e-manual (the servo datasheets in
:mod:`sea_arm.catalogue.dynamixel`), or a modelling choice.
"""

from __future__ import annotations

from .dynamixel import DYNAMIXEL, PAPER_TORQUE_LIMIT_REGISTER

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


def eq1_ks_nm_per_deg(model: str) -> float:
    """The paper's eq. 1 spring of ``model`` at 12 V and the paper's Torque Limit register,
    rounded to 0.1 mN m/deg (the built-in arm's shoulder)."""
    return round(
        eq1_stiffness_nm_per_deg(servo_max_torque_nm(model, 12.0, PAPER_TORQUE_LIMIT_REGISTER)), 4
    )
