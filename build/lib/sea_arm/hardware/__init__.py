"""The bench on real (or emulated) Dynamixel servos: what ``sea-arm hw`` does.

It owns the packets' framing on the device side (:mod:`.protocol`), the control tables and their
unit conversions (:mod:`.control_table`), the bus over dynamixel-sdk (:mod:`.bus`), the spring
encoder sources (:mod:`.encoders`), the bench on the bus with its hard limits (:mod:`.session`),
the torque-off guard and its watchdog (:mod:`.guard`), a scenario run on the servos
(:mod:`.run`), the read-only check (:mod:`.check`) and the pty emulator the tests run against
(:mod:`.emulator`). The controller is not here: it is the simulation's (``hybrid_step``, the
estimator, the configuration).
"""

from .bus import BusError, DynamixelBus
from .check import check_bench
from .emulator import Emulator
from .guard import TorqueGuard
from .run import run_on_hardware
from .session import BenchOnBus, HardwareLimitError, HardwareOptions

__all__ = [
    "BenchOnBus",
    "BusError",
    "DynamixelBus",
    "Emulator",
    "HardwareLimitError",
    "HardwareOptions",
    "TorqueGuard",
    "check_bench",
    "run_on_hardware",
]
