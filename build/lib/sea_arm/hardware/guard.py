"""Torque off when a hardware run ends, however it ends.

- a normal end, an error, Ctrl-C, SIGTERM, SIGHUP: the run's ``finally`` (and an ``atexit``
  hook, in case) writes Torque Enable 0 and LED 0 to every servo;
- SIGKILL (or a crash of the interpreter) runs nothing of the process: a **watchdog process**,
  started in its own session, holds the read end of a pipe from the run; when the pipe closes
  without the run's "released" line, the run is gone, and the watchdog opens the port itself and
  writes Torque Enable 0 (three tries, each read back);
- what cannot be covered from here: the watchdog killed too (``kill -9`` of both, the OOM
  killer, a power cut of the computer), or the USB adapter unplugged. Then the servo keeps its
  last goal with torque on: MX protocol 1.0 firmware has no bus watchdog; protocol 2.0 firmware
  (MX 2.0, X-series) has Bus Watchdog (98), which *stops* the servo where it is but keeps its
  torque on (e-manual). Power the servos from a supply with an emergency stop.

This file, run as a script, is the watchdog (started by :class:`TorqueGuard`; it imports only
dynamixel-sdk, so it is up in a fraction of a second).
"""

from __future__ import annotations

import atexit
import contextlib
import json
import subprocess
import sys

RELEASED = b"released\n"
TRIES = 3


def torque_off(bus, servo_ids: list[int], torque_address: int, led_address: int) -> bool:
    """Torque Enable 0 and LED 0 on every servo, each read back; True if all are off."""
    from .bus import BusError

    done = True
    for device_id in servo_ids:
        off = False
        for _ in range(TRIES):
            with contextlib.suppress(BusError):
                bus.write(device_id, torque_address, 1, 0)
                off = bus.read(device_id, torque_address, 1) == 0
                with contextlib.suppress(BusError):
                    bus.write(device_id, led_address, 1, 0)
                if off:
                    break
        done = done and off
    return done


class TorqueGuard:
    """Arm with :meth:`arm` once the servos are configured; :meth:`release` torques them off
    (idempotent) and stops the watchdog."""

    def __init__(self, bus, servo_ids: list[int], torque_address: int, led_address: int,
                 watchdog: bool = True):  # fmt: skip
        self.bus, self.servo_ids = bus, servo_ids
        self.torque_address, self.led_address = torque_address, led_address
        self.watchdog = watchdog
        self.process: subprocess.Popen | None = None
        self.released = False
        self.off = False

    def arm(self) -> None:
        atexit.register(self.release)
        if not self.watchdog:
            return
        spec = {"port": self.bus.port_name, "baud": self.bus.baud, "protocol": self.bus.protocol,
                "ids": self.servo_ids, "torque_address": self.torque_address,
                "led_address": self.led_address}  # fmt: skip
        self.process = subprocess.Popen(
            [sys.executable, __file__, json.dumps(spec)],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True,  # a Ctrl-C or a kill of the run's process group spares it
        )  # fmt: skip

    def release(self) -> bool:
        if self.released:
            return self.off
        self.released = True
        self.bus.recover()  # an interrupt may have landed in the middle of a transaction
        self.off = torque_off(self.bus, self.servo_ids, self.torque_address, self.led_address)
        if self.process is not None:
            with contextlib.suppress(OSError, ValueError):
                if self.off:  # else the watchdog tries too, once this process has let go
                    self.process.stdin.write(RELEASED)
                self.process.stdin.close()
            if self.off:
                with contextlib.suppress(subprocess.TimeoutExpired):
                    self.process.wait(timeout=2.0)
        return self.off


def _watch(spec: dict) -> int:
    """The watchdog: wait for the run's pipe to close; if it was not released, torque off. Runs
    as a script (no sea-arm import: it starts in a fraction of a second and stays small)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # only the pipe ends it
    received = sys.stdin.buffer.read()
    if received.endswith(RELEASED):
        return 0
    import dynamixel_sdk as sdk

    for _ in range(TRIES):
        port = sdk.PortHandler(spec["port"])
        handler = sdk.PacketHandler(float(spec["protocol"]))
        try:
            if not port.setBaudRate(spec["baud"]):
                continue
        except Exception:  # the port is gone: nothing more can be done from here
            return 1
        try:
            done = True
            for device_id in spec["ids"]:
                off = False
                for _ in range(TRIES):
                    handler.write1ByteTxRx(port, device_id, spec["torque_address"], 0)
                    value, result, _ = handler.read1ByteTxRx(port, device_id,
                                                             spec["torque_address"])  # fmt: skip
                    handler.write1ByteTxRx(port, device_id, spec["led_address"], 0)
                    if result == sdk.COMM_SUCCESS and value == 0:
                        off = True
                        break
                done = done and off
            if done:
                return 0
        finally:
            port.closePort()
    return 1


if __name__ == "__main__":
    sys.exit(_watch(json.loads(sys.argv[1])))
