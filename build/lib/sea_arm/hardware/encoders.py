"""The spring encoder as a pluggable source of the spring's deflection [rad].

- ``dynamixel:ID``: a Dynamixel-style device on the servo bus (sea-arm's spring-encoder device,
  :data:`~sea_arm.hardware.control_table.ENCODER`): read in the same group read as the servo
  (its Present Position, a signed count of ``counts_per_rev`` per revolution from its zero);
- ``serial:PORT@BAUD``: a separate serial line on which the encoder's board prints one line per
  sample, the signed deflection count in ASCII followed by ``\\n`` (``-17\\n``), as fast as it
  likes; each period takes the last complete line (older lines are dropped; a reading older than
  ``stale_s`` is an error).
"""

from __future__ import annotations

import math
import time

from ..errors import ConfigError
from .bus import BusError


def parse_source(text: str) -> tuple[str, str, int | None]:
    """``dynamixel:ID`` -> ("dynamixel", ID, None); ``serial:PORT@BAUD`` -> ("serial", PORT,
    BAUD); one-line error otherwise."""
    kind, _, rest = text.partition(":")
    if kind == "dynamixel" and rest.isdigit() and 0 <= int(rest) <= 252:
        return kind, rest, None
    if kind == "serial" and "@" in rest:
        port, _, baud = rest.rpartition("@")
        if port and baud.isdigit():
            return kind, port, int(baud)
    raise ConfigError("--encoder", text, "dynamixel:ID (0-252) or serial:PORT@BAUD")


class SerialLineEncoder:
    """Deflection from text lines on a serial port (pyserial)."""

    def __init__(self, port: str, baud: int, counts_per_rev: int, stale_s: float = 0.1):
        import serial

        try:
            self.serial = serial.Serial(port, baud, timeout=0)
        except (serial.SerialException, OSError) as err:
            raise BusError(f"--encoder=serial:{port}@{baud}: cannot open ({err})") from None
        self.counts_per_rev, self.stale_s = counts_per_rev, stale_s
        self.buffer = b""
        self.last_counts: int | None = None
        self.last_time = -math.inf

    def read_rad(self) -> float:
        data = self.serial.read(self.serial.in_waiting or 1)
        now = time.monotonic()
        if data:
            self.buffer += data
            *lines, self.buffer = self.buffer.split(b"\n")
            for line in reversed(lines):
                try:
                    self.last_counts = int(line.strip())
                    self.last_time = now
                    break
                except ValueError:
                    continue  # a torn or garbled line
        if self.last_counts is None or now - self.last_time > self.stale_s:
            raise BusError(f"spring encoder on {self.serial.port}: no reading for "
                           f"{self.stale_s:g} s")  # fmt: skip
        return self.last_counts * 2.0 * math.pi / self.counts_per_rev

    def close(self) -> None:
        self.serial.close()
