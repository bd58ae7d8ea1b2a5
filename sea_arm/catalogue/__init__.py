"""The numbers every model starts from, each with its source: the Dynamixel datasheets and the
paper's values."""

from .dynamixel import (
    DYNAMIXEL,
    MX_PROTOCOL1,
    P_PROTOCOL2,
    PAPER_TORQUE_LIMIT_REGISTER,
    PROTOCOL2_CYCLE_S,
    REGISTER_FULL_SCALE,
    RPM,
    TICKS_PER_REV,
    X_PROTOCOL2,
    ControlTable,
    DynamixelDatasheet,
)
from .paper import (
    PAPER_DESIGN_DEFLECTION_DEG,
    PAPER_ENCODER_RESOLUTION_DEG,
    PAPER_KS_NM_PER_DEG,
    PAPER_UPPER_LIMIT_DEG,
    TPU_RETARDATION_TIME_S,
    eq1_ks_nm_per_deg,
    eq1_stiffness_nm_per_deg,
    servo_max_torque_nm,
)

__all__ = [
    "ControlTable",
    "DYNAMIXEL",
    "DynamixelDatasheet",
    "MX_PROTOCOL1",
    "PAPER_DESIGN_DEFLECTION_DEG",
    "PAPER_ENCODER_RESOLUTION_DEG",
    "PAPER_KS_NM_PER_DEG",
    "PAPER_TORQUE_LIMIT_REGISTER",
    "PAPER_UPPER_LIMIT_DEG",
    "PROTOCOL2_CYCLE_S",
    "P_PROTOCOL2",
    "REGISTER_FULL_SCALE",
    "RPM",
    "TICKS_PER_REV",
    "TPU_RETARDATION_TIME_S",
    "X_PROTOCOL2",
    "eq1_ks_nm_per_deg",
    "eq1_stiffness_nm_per_deg",
    "servo_max_torque_nm",
]
