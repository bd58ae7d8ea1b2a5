"""How long a controller period's bus traffic takes on a Dynamixel bus, and so how old the
readings are when the controller gets them and how late its goals arrive.

One controller period reads every device (servos and spring encoders) in one group read (bulk
read on protocol 1.0, sync read on 2.0) and writes every goal in one sync write:

.. math::

    t_{read} &= t_{tx}(\\text{instruction}) + \\textstyle\\sum_i \\big(t_{rd} +
                t_{tx}(\\text{status}_i)\\big) + t_{lt} \\\\
    t_{write} &= t_{tx}(\\text{sync write}), \\qquad t_{tx}(n) = 10\\,n / \\text{baud}

with :math:`t_{rd}` the Return Delay Time register (2 us a unit), :math:`t_{lt}` the USB-serial
adapter's latency timer (an FTDI chip holds a short packet that long before the host sees it;
16 ms by default, 1 ms once set) and 10 bits a byte (8N1). A reading is
:math:`t_{read} - t_{tx}(\\text{instruction})` old when the controller has it (the first
device's; the last one's is a little younger), a goal reaches the servo :math:`t_{write}` after
it is computed, and a period needs :math:`t_{read} + t_{write}`: more than the controller's
period, and the loop cannot keep its rate (the bus refuses it, :class:`BusTiming.check`).

Packet sizes, from the protocols (e-manual): protocol 1.0 packets carry 6 bytes around their
parameters (FF FF ID LEN INST/ERR CHK), a bulk read 3 parameter bytes a device, a sync write 1 +
its data; protocol 2.0 packets 10 (FF FF FD 00 ID LEN LEN INST CRC CRC), statuses 11, a sync
read 4 + 1 a device, a sync write 4 + (1 + data) a device. The readings: Present Position,
Speed and Load on 1.0 (6 bytes), Present Current, Velocity and Position on 2.0 (10 bytes); a
goal is 2 bytes (1.0) or 4 (2.0).
"""

from __future__ import annotations

from dataclasses import dataclass

BITS_PER_BYTE = 10  # 8N1: a start bit, 8 data bits, a stop bit
RETURN_DELAY_UNIT_S = 2e-6  # Return Delay Time register unit (e-manual)
_PACKET = {1: (6, 6), 2: (10, 11)}  # (instruction overhead, status overhead) [bytes]
_READ_BYTES = {1: 6, 2: 10}
_GOAL_BYTES = {1: 2, 2: 4}


@dataclass(frozen=True)
class BusTiming:
    """One controller period's bus times [s] for ``devices`` on a bus of ``protocol``."""

    read_s: float  # the group read, instruction to the last status in the host
    write_s: float  # the sync write of the goals
    age_s: float  # a reading's age when the controller gets it

    @property
    def cycle_s(self) -> float:
        return self.read_s + self.write_s

    @classmethod
    def of(cls, protocol: int, devices: int, servos: int, baud_rate: float,
           return_delay_us: float, latency_timer_ms: float) -> BusTiming:  # fmt: skip
        """The bus times of one period: ``devices`` read (servos and encoders), ``servos``
        goals written."""
        byte_s = BITS_PER_BYTE / baud_rate
        ins, status = _PACKET[protocol]
        if protocol == 1:
            read_ins = ins + 1 + 3 * devices  # bulk read: 0x00, then (length, id, address) each
            write = ins + 2 + servos * (1 + _GOAL_BYTES[1])  # sync write: address, length
        else:
            read_ins = ins + 4 + devices  # sync read: address (2), length (2), the ids
            write = ins + 4 + servos * (1 + _GOAL_BYTES[2])
        statuses = devices * (return_delay_us * 1e-6 + (status + _READ_BYTES[protocol]) * byte_s)
        age = statuses + latency_timer_ms * 1e-3
        return cls(read_ins * byte_s + age, write * byte_s, age)
