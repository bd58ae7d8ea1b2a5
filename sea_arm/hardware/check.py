"""``sea-arm hw check``: the bus, the IDs, the models and the registers, read and compared with the
configuration; nothing is written (pings and reads only), so it is safe on a live bench."""

from __future__ import annotations

import math

from ..config.schema import Config
from .bus import BusError
from .session import JOINT, BenchOnBus, HardwareOptions, Limits


def check_bench(config: Config, options: HardwareOptions) -> dict:
    """A report: ``ok`` and, per item, what was found and what ``hw run`` would do."""
    bench = BenchOnBus(config, options)
    report: dict = {"port": options.port, "baud": options.baud, "protocol": options.protocol,
                    "ok": False, "problems": [], "notes": []}  # fmt: skip
    try:
        report["devices"] = bench.open()
        servo = config.servos[JOINT]
        regs = bench.registers
        found = {name: bench.get(name) for name in
                 ("torque_enable", "p_gain", regs.cap_name(), "temperature_limit",
                  "present_position", "present_voltage", "present_temperature")}  # fmt: skip
        report["registers"] = found
        wanted = {"p_gain": regs.p_register(servo.p_gain),
                  regs.cap_name(): regs.cap_register(servo.torque_limit)}  # fmt: skip
        for name, value in wanted.items():
            if found[name] != value:
                report["notes"].append(f"{name} is {found[name]}; hw run writes {value}")
        if found["torque_enable"]:
            report["notes"].append("torque is on (a run left it so, or another program)")
        reading = bench.read()
        report["reading"] = {"motor_deg": math.degrees(reading.motor_rad),
                             "spring_deg": math.degrees(reading.spring_rad),
                             "voltage_v": reading.voltage_v,
                             "temperature_c": reading.temperature_c}  # fmt: skip
        from ..model.description import ROBOTS
        from ..model.dynamics import RobotModel

        lower, upper = RobotModel(ROBOTS[JOINT].urdf).position_limits[f"{JOINT}_motor"]
        try:
            Limits(config, options, lower, upper, found["temperature_limit"]).check(reading, 0, 0)
        except Exception as err:
            report["problems"].append(str(err))
    except BusError as err:
        report["problems"].append(str(err))
    finally:
        bench.close()
    report["ok"] = not report["problems"]
    return report
