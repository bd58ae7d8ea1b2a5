"""An emulated Dynamixel bus on a pseudo-terminal: the bench's servo and spring encoder, backed by
sea-arm's own servo and spring models, so the hardware backend runs with no hardware.

:class:`Emulator` opens a pty (``os.openpty``); its slave (``/dev/pts/N``) is the "serial port"
the backend (dynamixel-sdk, pyserial) opens. Behind it:

- the **bench** as :class:`~sea_arm.actuator.lumped.LumpedSea`: the servo's rotor (datasheet
reflected
  inertia plus the hub's), the spring (the configuration's, with the ``plant`` factors: the
  emulated hardware may differ from the belief), the output link (its inertia and gravity from
  the URDF through Pinocchio), the motor's joint limits; stepped at ``physics.rate_hz`` in wall
  time;
- **the servo** (ID ``servo_id``): a :class:`~sea_arm.actuator.servo.DynamixelServo` whose P gain,
torque
  cap, goal and Torque Enable are its control-table registers (:mod:`.control_table`), which
  report its position, speed, load, voltage and temperature; with Torque Enable 0 it gives no
  torque;
- **the spring encoder**: a Dynamixel-style device (ID ``encoder_id``) on the same bus, or lines
  on a second pty (:mod:`.encoders`), at the configuration's encoder resolution and noise;
- **the person**: the scenario's pushes (``bench-fixed``, ``bench-sine-disturbed``; force
  pushes at the tip) on the scenario's time line, which starts when the servo's LED is switched
  on (the backend lights it when a run starts: on a real bench it tells the person when to push);
- **the servo's own fail-safes**, as the firmware has them: protocol 2.0's Bus Watchdog (98)
  freezes the goal (the servo holds where it is, torque on) when no instruction came for its
  time; protocol 1.0 MX firmware has none (a servo whose controller dies keeps its last goal).

Instructions: ping, read, write, sync write, bulk read (1.0 and 2.0), sync read (2.0). Status
packets follow at once on an ideal bus; with ``bus.timed`` each reply waits for its bytes and
the instruction's at the baud rate, a Return Delay Time per status packet and the adapter's
latency timer (:mod:`sea_arm.catalogue.bus_timing`). The servo model carries the configuration's
friction, backlash (its Present Position reads the horn), supply sag and winding temperature
(Present Temperature, and the overheating shutdown clears Torque Enable). Faults for tests:
``faults={"temperature_c": (90.0, 2.0)}`` sets the servo's temperature at 2 s of the scenario.
``status_path``: a JSON file, rewritten every 20 ms, with each device's Torque Enable, LED, goal
and position and the instruction counts (what the tests look at while a backend owns the bus).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import select
import threading
import time
import tty
from pathlib import Path

import numpy as np

from ..actuator.lumped import LumpedSea, sinusoidal_gravity
from ..actuator.servo import DynamixelServo, plant_servo_config
from ..actuator.spring import SpringModel
from ..catalogue.dynamixel import DYNAMIXEL
from ..config.schema import Config, ServoConfig
from ..model.description import ROBOTS
from ..model.dynamics import RobotModel
from . import protocol as p
from .control_table import (
    DEFAULT_ZERO_TICK,
    ENCODER,
    P_GAIN_2_PER_1,
    PWM_FULL_SCALE_2,
    TABLES,
    TICKS_PER_REV,
    ControlTable,
)

JOINT = "bench"
STATUS_PERIOD_S = 0.02
POLL_S = 0.002  # the bus thread's select timeout [s]
WATCHDOG_UNIT_S = 0.020  # Bus Watchdog (98) unit (e-manual)
SPEED_UNIT_1_RPM = 0.114  # protocol 1.0 Present Speed unit (e-manual)
SPEED_UNIT_2_RPM = 0.229  # protocol 2.0 Present Velocity unit (e-manual)


class Device:
    """A control table in memory."""

    def __init__(self, table: ControlTable, device_id: int):
        self.table = table
        self.memory = bytearray(table.memory_size)
        for name, reg in table.registers.items():
            self.set(name, reg.initial)
        self.set("model_number", table.model_number)
        self.set("id", device_id)
        self.writes = 0  # write instructions that changed a register

    @property
    def device_id(self) -> int:
        return self.get("id")

    def get(self, name: str) -> int:
        reg = self.table[name]
        return int.from_bytes(self.memory[reg.address : reg.address + reg.size], "little")

    def set(self, name: str, value: int) -> None:
        reg = self.table[name]
        value &= (1 << (8 * reg.size)) - 1
        self.memory[reg.address : reg.address + reg.size] = value.to_bytes(reg.size, "little")

    def read(self, address: int, length: int) -> bytes | None:
        if address + length > len(self.memory):
            return None
        return bytes(self.memory[address : address + length])

    def write(self, address: int, data: bytes) -> bool:
        """False when the range holds a read-only register or runs past the table."""
        end = address + len(data)
        if end > len(self.memory):
            return False
        for reg in self.table.registers.values():
            if reg.address < end and address < reg.address + reg.size and not reg.writable:
                return False
        if self.memory[address:end] != data:
            self.writes += 1
        self.memory[address:end] = data
        return True


class Emulator:
    """The emulated bench behind a pty; use as a context manager or call :meth:`stop`.

    Args:
        config: the run's configuration (the bench robot): the spring, the plant factors, the
            sensors and the scenario's pushes.
        protocol: 1 (MX firmware 1.0) or 2 (MX 2.0 / X-series table).
        servo_id, encoder_id: bus IDs; ``encoder_id`` None: no encoder on the bus.
        serial_encoder: also stream the encoder as text lines on a second pty.
        zero_tick: the servo tick of the joint's zero.
        encoder_counts_per_rev: the spring encoder's resolution (default: the configuration's
            ``sensors.encoder_resolution_deg``).
        start_angle_rad: where the arm rests at power-on (torque off) [rad].
        lockstep: the emulator's clock moves only with :meth:`tick` (no physics thread): what
            a test sees after ``tick(0.3)`` is 0.3 s of the bench whatever the host's load.
    """

    def __init__(self, config: Config, protocol: int = 1, servo_id: int = 1,
                 encoder_id: int | None = 2, serial_encoder: bool = False,
                 zero_tick: int = DEFAULT_ZERO_TICK, encoder_counts_per_rev: int | None = None,
                 status_path: str | Path | None = None, faults: dict | None = None,
                 start_angle_rad: float = 0.0, lockstep: bool = False):  # fmt: skip
        if config.robot != JOINT:
            raise ValueError(f"the emulator models the bench, not {config.robot!r}")
        self.config, self.protocol, self.zero_tick = config, protocol, zero_tick
        servo_cfg = config.servos[JOINT]
        self.servo_model = servo_cfg.model
        self.servo = Device(TABLES[(servo_cfg.model, protocol)], servo_id)
        self.encoder = Device(ENCODER[protocol], encoder_id) if encoder_id is not None else None
        self.devices = {self.servo.device_id: self.servo}
        if self.encoder is not None:
            self.devices[self.encoder.device_id] = self.encoder
        resolution = math.radians(config.sensors.encoder_resolution_deg)
        self.encoder_counts_per_rev = encoder_counts_per_rev or int(round(2 * math.pi / resolution))
        self.noise_std_rad = math.radians(config.sensors.noise_std_deg)
        self.rng = np.random.default_rng(config.seed)
        self.faults = dict(faults or {})
        self.status_path = Path(status_path) if status_path else None
        self._build_world(start_angle_rad)
        self._lock = threading.Lock()
        self._running = False
        self.lockstep = lockstep
        self._virtual_s = 0.0  # the lock-step clock [s]
        self.parser = p.Parser(protocol)
        self.instructions = 0
        self.scenario_start_s: float | None = None
        self.last_instruction_s = 0.0
        self.watchdog_tripped = False
        self.master_fd, slave_fd = os.openpty()
        tty.setraw(slave_fd)
        self._slave_keep = slave_fd  # held open: the master never sees EIO between clients
        self.port = os.ttyname(slave_fd)
        self.line_master = self.line_port = None
        if serial_encoder:
            self.line_master, line_slave = os.openpty()
            tty.setraw(line_slave)
            self._line_keep = line_slave
            self.line_port = os.ttyname(line_slave)
            os.set_blocking(self.line_master, False)

    # --- the world ------------------------------------------------------------------------------

    def _build_world(self, start_angle_rad: float) -> None:
        import dataclasses

        import pinocchio as pin

        cfg, plant = self.config, self.config.plant
        model = RobotModel(ROBOTS[JOINT].urdf)
        q = model.q_from_dict({})
        mass = pin.crba(model.model, model.data, q)
        motor_v, spring_v = model.v_index[f"{JOINT}_motor"], model.v_index[f"{JOINT}_spring"]
        output_inertia = float(mass[spring_v, spring_v]) * plant.mass_scale
        hub_inertia = float(mass[motor_v, motor_v] - mass[spring_v, spring_v])
        spring = SpringModel.from_config(cfg.springs[JOINT])
        spring = dataclasses.replace(
            spring,
            stiffness_nm_per_rad=spring.stiffness_nm_per_rad * plant.ks_scale,
            stop_stiffness_nm_per_rad=spring.stop_stiffness_nm_per_rad * plant.ks_scale,
            damping_nm_s_per_rad=spring.damping_nm_s_per_rad * plant.damping_scale,
        )
        lower, upper = model.position_limits[f"{JOINT}_motor"]
        self.dt_s = 1.0 / cfg.physics.rate_hz
        # the servo's registers set its gains and cap (see _sync_servo)
        # friction, backlash, supply sag and winding temperature as the configuration's servo
        # (and the plant factors) has them; gains and cap from the registers
        servo_cfg = cfg.servos.get(JOINT)
        if servo_cfg is None or servo_cfg.model != self.servo_model:
            servo_cfg = ServoConfig(model=self.servo_model)
        self.plant_servo = DynamixelServo(plant_servo_config(servo_cfg, plant), lower, upper,
                                          quantised=True, dt_s=self.dt_s)  # fmt: skip
        # the bus's timing (config.bus): a status packet leaves after the Return Delay Time and
        # its bytes at the baud rate, and the adapter's latency timer holds it before the host
        bus = cfg.bus
        self.bus_byte_s = 10.0 / bus.baud_rate if bus.timed else 0.0
        self.bus_return_delay_s = bus.return_delay_us * 1e-6 if bus.timed else 0.0
        self.bus_hold_s = (self.bus_return_delay_s + bus.latency_timer_ms * 1e-3
                           if bus.timed else 0.0)  # fmt: skip
        self.stall_torque_nm = DYNAMIXEL[self.servo_model].at_supply(cfg.servos[JOINT].supply_v)[0]
        gravity_scale = cfg.physics.gravity_m_per_s2 / 9.81 * plant.mass_scale
        gravity = sinusoidal_gravity(model, f"{JOINT}_spring")
        self.sea = LumpedSea(
            self.plant_servo,
            spring,
            DYNAMIXEL[self.servo_model].armature_kg_m2 + hub_inertia,
            output_inertia,
            (lambda angle: gravity_scale * gravity(angle)) if gravity_scale else None,
            (lower, upper),
        )
        self.sea.reset(start_angle_rad, start_angle_rad)
        tip = model.frame_position(q, "bench_tip")
        axis = model.frame_position(q, "bench_arm")
        self.lever_m = float(np.linalg.norm(tip - axis))
        self.pushes = []
        params = cfg.scenario
        if params is not None and hasattr(params, "push_start_s"):
            if getattr(params, "push_kind", "force") != "force":
                raise ValueError("the emulator's person pushes as a force source only "
                                 "(scenario.push_kind = force)")  # fmt: skip
            from ..world.disturbance import pushes_from_lists

            self.pushes = pushes_from_lists(
                "scenario", params.push_start_s, params.push_rise_s, params.push_hold_s,
                params.push_release_s, params.push_force_n, np.random.default_rng(cfg.seed),
                params.timing_jitter_s, params.force_jitter_fraction,
            )  # fmt: skip
        self.time_s = 0.0
        self._clock_zero = None

    def _sync_servo(self) -> None:
        """The servo model's gains, cap and goal from its registers."""
        s, servo = self.servo, self.plant_servo
        on = s.get("torque_enable") == 1
        if self.protocol == 1:
            kp = s.get("p_gain") / 8.0
            cap = self.stall_torque_nm * min(s.get("torque_limit"), s.get("max_torque")) / 1023
        else:
            kp = s.get("p_gain") / P_GAIN_2_PER_1 / 8.0
            cap = self.stall_torque_nm * s.get("pwm_limit") / PWM_FULL_SCALE_2
        servo.kp = kp if on else 0.0
        servo.max_torque_nm = cap * self.config.plant.servo_torque_scale if on else 0.0
        goal = s.get("goal_position")
        if self.protocol == 2:
            goal = p_signed(goal)
        servo.set_goal((goal - self.zero_tick) * 2 * math.pi / TICKS_PER_REV)

    def external_torque_nm(self) -> float:
        if self.scenario_start_s is None or not self.pushes:
            return 0.0
        t = self.time_s - self.scenario_start_s
        return self.lever_m * sum(q.magnitude(t) for q in self.pushes)

    def advance(self, now_s: float) -> None:
        """Physics up to wall time ``now_s`` (seconds since :meth:`start`); call with the lock."""
        while self.time_s + self.dt_s <= now_s:
            self.sea.step(self.dt_s, self.external_torque_nm())
            self.time_s += self.dt_s
        self._apply_faults()
        self._check_watchdog()
        self._refresh_registers()

    def _apply_faults(self) -> None:
        if self.scenario_start_s is None:
            return
        t = self.time_s - self.scenario_start_s
        for name, (value, at_s) in self.faults.items():
            if t >= at_s:
                register = {"temperature_c": "present_temperature",
                            "voltage_v": "present_voltage"}[name]  # fmt: skip
                self.servo.set(register, int(round(value * (10 if name == "voltage_v" else 1))))

    def _check_watchdog(self) -> None:
        if self.protocol != 2 or self.watchdog_tripped:
            return
        limit = self.servo.get("bus_watchdog")
        if 0 < limit <= 127 and self.servo.get("torque_enable") == 1:
            if self.time_s - self.last_instruction_s > limit * WATCHDOG_UNIT_S:
                self.watchdog_tripped = True  # the servo stops where it is, torque on
                self.servo.set("bus_watchdog", 0xFF)
                here = round(self.zero_tick + self.sea.horn_rad * TICKS_PER_REV / (2 * math.pi))
                self.servo.set("goal_position", here)
                self._sync_servo()

    def _reading(self, angle_rad: float, counts_per_rev: int) -> int:
        if self.noise_std_rad > 0:
            angle_rad += float(self.rng.normal(0.0, self.noise_std_rad))
        return int(round(angle_rad * counts_per_rev / (2 * math.pi)))

    def _refresh_registers(self) -> None:
        s, sea = self.servo, self.sea
        s.set("present_position", self.zero_tick + self._reading(sea.horn_rad, TICKS_PER_REV))
        rpm = sea.motor_rad_s * 60 / (2 * math.pi)
        if self.protocol == 1:
            speed = min(1023, int(round(abs(rpm) / SPEED_UNIT_1_RPM)))
            s.set("present_speed", speed | (1024 if rpm < 0 else 0))
            load = min(1023, int(round(abs(sea.servo_torque_nm) / self.stall_torque_nm * 1023)))
            s.set("present_load", load | (1024 if sea.servo_torque_nm < 0 else 0))
        else:
            s.set("present_velocity", int(round(rpm / SPEED_UNIT_2_RPM)))
        s.set("moving", 1 if abs(rpm) > 1.0 else 0)
        servo = self.plant_servo
        if servo.thermal_k_per_w > 0 and "temperature_c" not in self.faults:
            s.set("present_temperature", int(round(servo.temperature_c)))
            if servo.shutdown and s.get("torque_enable") == 1:  # the overheating alarm
                s.set("torque_enable", 0)
                self._sync_servo()
        if self.encoder is not None:
            counts = self._reading(sea.deflection_rad, self.encoder_counts_per_rev)
            self.encoder.set("present_position", counts)

    # --- the bus --------------------------------------------------------------------------------

    def handle(self, ins: p.Instruction) -> bytes:
        """The status packet(s) answering ``ins`` (b"" for none)."""
        status = p.status_1 if self.protocol == 1 else p.status_2
        self.instructions += 1
        self.last_instruction_s = self.time_s
        if ins.code == p.SYNC_WRITE:
            self._sync_write(ins.params)
            return b""
        if ins.code == p.BULK_READ or ins.code == p.SYNC_READ:
            return self._group_read(ins)
        device = self.devices.get(ins.device_id)
        if device is None:
            return b""
        if ins.code == p.PING:
            if self.protocol == 1:
                return status(device.device_id, 0)
            info = device.table.model_number.to_bytes(2, "little") + bytes([device.get("firmware")])
            return status(device.device_id, 0, info)
        if ins.code == p.READ:
            address, length = self._address_length(ins.params)
            data = device.read(address, length)
            if data is None:
                return status(device.device_id, self._error_range())
            return status(device.device_id, 0, data)
        if ins.code == p.WRITE:
            split = 1 if self.protocol == 1 else 2
            address = int.from_bytes(ins.params[:split], "little")
            ok = self._write(device, address, ins.params[split:])
            return status(device.device_id, 0 if ok else self._error_range())
        return status(device.device_id, p.ERROR_1_RANGE if self.protocol == 1
                      else p.ERROR_2_INSTRUCTION)  # fmt: skip

    def _error_range(self) -> int:
        return p.ERROR_1_RANGE if self.protocol == 1 else p.ERROR_2_DATA_RANGE

    def _address_length(self, params: bytes) -> tuple[int, int]:
        if self.protocol == 1:
            return params[0], params[1]
        return int.from_bytes(params[0:2], "little"), int.from_bytes(params[2:4], "little")

    def _write(self, device: Device, address: int, data: bytes) -> bool:
        if device is self.servo and self.watchdog_tripped:
            goal = self.servo.table["goal_position"]
            if address < goal.address + goal.size and goal.address < address + len(data):
                return False  # goal values are read-only after a Bus Watchdog error
        was_led = self.servo.get("led")
        ok = device.write(address, data)
        if device is self.servo:
            if self.protocol == 2 and self.watchdog_tripped and self.servo.get("bus_watchdog") == 0:
                self.watchdog_tripped = False  # writing 0 clears the error (e-manual)
            led = self.servo.get("led")
            if was_led == 0 and led == 1 and self.scenario_start_s is None:
                self.scenario_start_s = self.time_s  # the person starts the time line
            elif was_led == 1 and led == 0:
                self.scenario_start_s = None  # and stops; the next run starts it again
            self._sync_servo()
        return ok

    def _sync_write(self, params: bytes) -> None:
        if self.protocol == 1:
            address, length, items = params[0], params[1], params[2:]
            stride = 1 + length
        else:
            address = int.from_bytes(params[0:2], "little")
            length = int.from_bytes(params[2:4], "little")
            items, stride = params[4:], 1 + length
        for k in range(0, len(items) - stride + 1, stride):
            device = self.devices.get(items[k])
            if device is not None:
                self._write(device, address, items[k + 1 : k + stride])

    def _group_read(self, ins: p.Instruction) -> bytes:
        status = p.status_1 if self.protocol == 1 else p.status_2
        out = b""
        if ins.code == p.SYNC_READ:  # 2.0: address, length, IDs
            address, length = self._address_length(ins.params)
            asks = [(i, address, length) for i in ins.params[4:]]
        elif self.protocol == 1:  # 1.0 bulk read: 0x00, then (length, ID, address) triples
            body = ins.params[1:]
            asks = [(body[k + 1], body[k + 2], body[k]) for k in range(0, len(body) - 2, 3)]
        else:  # 2.0 bulk read: (ID, address, length) of 5 bytes
            body = ins.params
            asks = [(body[k], int.from_bytes(body[k + 1:k + 3], "little"),
                     int.from_bytes(body[k + 3:k + 5], "little"))
                    for k in range(0, len(body) - 4, 5)]  # fmt: skip
        for device_id, address, length in asks:
            device = self.devices.get(device_id)
            if device is None:
                continue  # no answer: the controller times out, as on a real bus
            data = device.read(address, length)
            out += (
                status(device_id, 0, data)
                if data is not None
                else status(device_id, self._error_range())
            )
        return out

    # --- threads ------------------------------------------------------------------------------

    def start(self) -> str:
        """Start the physics and bus threads; returns the port to open."""
        self._running = True
        self._t0 = time.monotonic()

        self._threads = [threading.Thread(target=self._bus_loop, daemon=True)]
        if not self.lockstep:
            self._threads.append(threading.Thread(target=self._physics_loop, daemon=True))
        if self.status_path is not None or self.line_master is not None:
            self._threads.append(threading.Thread(target=self._side_loop, daemon=True))
        for thread in self._threads:
            thread.start()
        return self.port

    def now_s(self) -> float:
        """The emulator's time since :meth:`start` [s]: the wall clock's, or in lock-step the
        sum of the :meth:`tick` calls."""
        if self.lockstep:
            return self._virtual_s
        return time.monotonic() - self._t0

    def tick(self, seconds: float) -> None:
        """Lock-step only: move the bench ``seconds`` on (physics, faults, the bus watchdog)."""
        if not self.lockstep:
            raise RuntimeError("tick() drives a lock-step emulator (Emulator(..., lockstep=True))")
        with self._lock:
            self._virtual_s += seconds
            self.advance(self._virtual_s)

    def _physics_loop(self) -> None:
        while self._running:
            with self._lock:
                self.advance(self.now_s())
            time.sleep(self.dt_s / 2)

    def _bus_loop(self) -> None:
        while self._running:
            ready, _, _ = select.select([self.master_fd], [], [], POLL_S)
            if not ready:
                continue
            try:
                data = os.read(self.master_fd, 4096)
            except OSError:
                continue
            with self._lock:
                self.advance(self.now_s())
                reply = b"".join(self.handle(ins) for ins in self.parser.feed(data))
            if reply and (self.bus_byte_s or self.bus_hold_s):
                # the instruction's bytes, the reply's, a return delay per status packet and
                # the adapter's latency timer once the bus goes quiet
                header = b"\xff\xff\xfd" if self.protocol == 2 else b"\xff\xff"
                statuses = max(1, reply.count(header))
                time.sleep((len(data) + len(reply)) * self.bus_byte_s + self.bus_hold_s
                           + (statuses - 1) * self.bus_return_delay_s)  # fmt: skip
            if reply:
                with contextlib.suppress(OSError):
                    os.write(self.master_fd, reply)

    def _side_loop(self) -> None:
        next_status = 0.0
        while self._running:
            now = self.now_s()
            if self.line_master is not None:
                with self._lock:
                    counts = self._reading(self.sea.deflection_rad, self.encoder_counts_per_rev)
                with contextlib.suppress(BlockingIOError, OSError):
                    os.write(self.line_master, f"{counts}\n".encode())
            if self.status_path is not None and now >= next_status:
                self._write_status()
                next_status = now + STATUS_PERIOD_S
            time.sleep(0.002)

    def status(self) -> dict:
        with self._lock:
            devices = {
                str(d.device_id): {
                    "torque_enable": d.get("torque_enable")
                    if "torque_enable" in d.table.registers
                    else None,
                    "led": d.get("led") if "led" in d.table.registers else None,
                    "writes": d.writes,
                }
                for d in self.devices.values()
            }
            return {
                "time_s": self.time_s,
                "port": self.port,
                "instructions": self.instructions,
                "dropped_packets": self.parser.dropped,
                "scenario_started": self.scenario_start_s is not None,
                "watchdog_tripped": self.watchdog_tripped,
                "motor_deg": math.degrees(self.sea.motor_rad),
                "arm_deg": math.degrees(self.sea.arm_rad),
                "devices": devices,
            }

    def _write_status(self) -> None:
        tmp = self.status_path.with_suffix(".tmp")
        tmp.write_text(json.dumps(self.status()))
        os.replace(tmp, self.status_path)

    def stop(self) -> None:
        self._running = False
        for thread in getattr(self, "_threads", []):
            thread.join(timeout=1.0)
        for fd in (self.master_fd, self._slave_keep, self.line_master,
                   getattr(self, "_line_keep", None)):  # fmt: skip
            if fd is not None:
                with contextlib.suppress(OSError):
                    os.close(fd)

    def __enter__(self) -> Emulator:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def p_signed(value: int) -> int:
    """A 4-byte register as two's complement (protocol 2.0 positions)."""
    return value - (1 << 32) if value >= 1 << 31 else value
