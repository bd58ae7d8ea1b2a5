"""The emulated Dynamixel bus: dynamixel-sdk (the independent reference for the packets) pings,
reads, writes, group-reads and sync-writes it over a pty in protocol 1.0 and 2.0; its physics
settles where the closed form says; protocol 2.0's Bus Watchdog freezes the goal as the
e-manual describes."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from sea_arm.hardware import protocol as p
from sea_arm.hardware.bus import BusError, DynamixelBus
from sea_arm.hardware.control_table import ENCODER_MODEL_NUMBER, TABLES
from sea_arm.hardware.emulator import Emulator
from sea_arm.runner import build_config

SETTLE_TOL_DEG = 0.2  # emulated rest vs the closed form: a servo tick and an encoder count
BAUD = 1_000_000
# The protocol tests run the emulator in lock-step (its clock moves with tick(), not the wall's)
# and give the SDK a status-packet budget for a loaded host, not for an adapter: the emulator's
# bus thread answers when the scheduler lets it, which two busy processes can delay past the
# SDK's default 34 ms. What is tested is the packets and the physics, not the host's latency.
LOADED_HOST_LATENCY_MS = 250.0


def test_crc_and_stuffing_agree_with_the_sdk():
    from dynamixel_sdk import PacketHandler

    sdk = PacketHandler(2.0)
    rng = np.random.default_rng(0)
    for n in (1, 7, 40, 200):
        data = bytes(rng.integers(0, 256, n, dtype=np.uint8))
        assert p.crc_2(data) == sdk.updateCRC(0, list(data), len(data))
    payload = b"\x03\x74\x00\xff\xff\xfd\x01\xff\xff\xfd"
    assert p.unstuff(p.stuff(payload)) == payload
    assert p.stuff(payload).count(b"\xff\xff\xfd\xfd") == 2


def test_the_parser_drops_corrupted_packets():
    good = p.instruction_1(1, p.READ, bytes([36, 2]))
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    parser = p.Parser(1)
    found = parser.feed(b"\x00\x13" + bytes(bad) + good[:3])
    assert found == [] and parser.dropped == 1
    assert parser.feed(good[3:]) == [p.Instruction(1, 1, p.READ, bytes([36, 2]))]


@pytest.mark.parametrize("protocol", [1, 2])
def test_the_sdk_drives_the_emulated_bench(protocol):
    config = build_config("bench-fixed")
    table = TABLES[("MX-28", protocol)]
    with (
        Emulator(config, protocol=protocol, lockstep=True) as emu,
        DynamixelBus(emu.port, BAUD, protocol, latency_timer_ms=LOADED_HOST_LATENCY_MS) as bus,
    ):
        assert bus.ping(1) == table.model_number
        assert bus.ping(2) == ENCODER_MODEL_NUMBER
        with pytest.raises(BusError, match="ID 7"):
            bus.ping(7)
        position = table["present_position"]
        goal = table["goal_position"]
        p_gain = table["p_gain"]
        assert bus.read(1, p_gain.address, p_gain.size) == p_gain.initial
        ticks = 1024 + 1024  # 90 deg from the joint's zero at tick 1024
        bus.write(1, goal.address, goal.size, ticks)
        bus.write(1, table["torque_enable"].address, 1, 1)
        for _ in range(150):  # 1.5 s of the bench at a 100 Hz loop
            bus.write_goals(goal.address, goal.size, {1: ticks})
            block = bus.read_block([(1, position.address, position.size),
                                    (2, position.address, position.size)])  # fmt: skip
            emu.tick(0.01)
        servo_ticks = int.from_bytes(block[1], "little")
        spring_counts = int.from_bytes(block[2], "little", signed=True)
        # closed form at rest, arm horizontal: the spring carries the arm's weight, g = Ks theta_s,
        # and the servo's P loop the same torque at its error
        sea = emu.sea
        gravity = sea.gravity_nm(math.pi / 2)
        ks = sea.spring.stiffness_nm_per_rad
        k_servo = emu.stall_torque_nm * emu.plant_servo.kp * 4096 / (2 * math.pi) / 1023
        spring_deg = math.degrees(spring_counts * 2 * math.pi / emu.encoder_counts_per_rev)
        servo_deg = (servo_ticks - 1024) * 360 / 4096
        assert spring_deg == pytest.approx(-math.degrees(gravity / ks), abs=SETTLE_TOL_DEG + 0.3)
        assert servo_deg == pytest.approx(90 - math.degrees(gravity / k_servo), abs=SETTLE_TOL_DEG)
        bus.write(1, table["torque_enable"].address, 1, 0)
        assert emu.status()["devices"]["1"]["torque_enable"] == 0


def test_protocol_2_bus_watchdog_freezes_the_goal():
    config = build_config("bench-fixed")
    table = TABLES[("MX-28", 2)]
    with (
        Emulator(config, protocol=2, lockstep=True) as emu,
        DynamixelBus(emu.port, BAUD, 2, latency_timer_ms=LOADED_HOST_LATENCY_MS) as bus,
    ):
        bus.write(1, table["goal_position"].address, 4, 2048)
        bus.write(1, table["torque_enable"].address, 1, 1)
        bus.write(1, table["bus_watchdog"].address, 1, 5)  # 5 x 20 ms
        emu.tick(0.09)  # 90 ms of silence: within the watchdog
        assert bus.read(1, table["bus_watchdog"].address, 1) == 5
        emu.tick(0.3)  # silence past 100 ms
        assert bus.read(1, table["bus_watchdog"].address, 1) == 0xFF  # -1: Bus Watchdog Error
        with pytest.raises(BusError, match="range"):
            bus.write(1, table["goal_position"].address, 4, 2100)
        assert bus.read(1, table["torque_enable"].address, 1) == 1  # it stops; torque stays on
        bus.write(1, table["bus_watchdog"].address, 1, 0)  # clears the error
        bus.write(1, table["goal_position"].address, 4, 2100)


def test_the_serial_line_encoder_reads_the_emulated_spring():
    """The encoder as a separate serial line (one signed count a line) instead of a bus device."""
    from sea_arm.hardware.session import BenchOnBus, HardwareOptions

    config = build_config("bench-fixed")
    with Emulator(config, protocol=1, encoder_id=None, serial_encoder=True) as emu:
        options = HardwareOptions(port=emu.port, encoder=f"serial:{emu.line_port}@115200")
        bench = BenchOnBus(config, options)
        assert "serial" in bench.open()["encoder"]
        bench.put("goal_position", 1024 + 1024)
        bench.put("torque_enable", 1)
        time.sleep(1.0)
        reading = bench.read()
        truth = emu.sea.deflection_rad
        bench.put("torque_enable", 0)
        bench.close()
    count = 2 * math.pi / emu.encoder_counts_per_rev
    assert abs(reading.spring_rad) > 2 * count  # the arm's weight deflects it (1.1 deg)
    assert reading.spring_rad == pytest.approx(truth, abs=1.5 * count)
