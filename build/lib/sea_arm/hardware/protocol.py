"""Dynamixel packet framing, protocol 1.0 and 2.0, for the device side (the emulator).

The controller side is dynamixel-sdk's; the tests check one against the other.

- **1.0**: ``FF FF ID LEN INST P... CHK``, ``LEN`` = parameters + 2, ``CHK = ~(ID + LEN + INST +
  P...) & 0xFF``; a status packet carries the error byte where the instruction was.
- **2.0**: ``FF FF FD 00 ID LEN_L LEN_H INST P... CRC_L CRC_H``, ``LEN`` = parameters + 3,
  CRC-16 (polynomial 0x8005, initial 0, MSB first) over everything before it; from the
  instruction on, ``FF FF FD`` is sent as ``FF FF FD FD`` (byte stuffing); a status packet is
  instruction ``0x55`` followed by the error byte.

(ROBOTIS e-manual, "Protocol 1.0" and "Protocol 2.0".)
"""

from __future__ import annotations

from dataclasses import dataclass

BROADCAST_ID = 0xFE
PING, READ, WRITE, SYNC_READ, SYNC_WRITE, BULK_READ = 0x01, 0x02, 0x03, 0x82, 0x83, 0x92
STATUS_2 = 0x55
HEADER_1 = b"\xff\xff"
HEADER_2 = b"\xff\xff\xfd\x00"
# error bits/codes of a status packet
ERROR_1_RANGE = 0x08  # protocol 1.0: "Range Error", an instruction out of range
ERROR_2_INSTRUCTION = 0x02  # protocol 2.0 error numbers
ERROR_2_DATA_RANGE = 0x04
ERROR_2_ACCESS = 0x07


@dataclass(frozen=True)
class Instruction:
    protocol: int
    device_id: int
    code: int
    params: bytes


def checksum_1(body: bytes) -> int:
    """Protocol 1.0 checksum of ID, LEN, INST/ERROR and the parameters."""
    return (~sum(body)) & 0xFF


def crc_2(data: bytes) -> int:
    """Protocol 2.0 CRC-16: polynomial 0x8005, initial 0, not reflected."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def stuff(payload: bytes) -> bytes:
    """``FF FF FD`` -> ``FF FF FD FD`` (protocol 2.0, instruction and parameters)."""
    out = bytearray()
    for k, byte in enumerate(payload):
        out.append(byte)
        if byte == 0xFD and k >= 2 and payload[k - 2 : k] == b"\xff\xff":
            out.append(0xFD)
    return bytes(out)


def unstuff(payload: bytes) -> bytes:
    out = bytearray()
    k = 0
    while k < len(payload):
        out.append(payload[k])
        if payload[k : k + 2] == b"\xfd\xfd" and out[-3:-1] == b"\xff\xff":
            k += 1  # drop the stuffed FD
        k += 1
    return bytes(out)


def status_1(device_id: int, error: int, params: bytes = b"") -> bytes:
    body = bytes([device_id, len(params) + 2, error]) + params
    return HEADER_1 + body + bytes([checksum_1(body)])


def status_2(device_id: int, error: int, params: bytes = b"") -> bytes:
    payload = stuff(bytes([STATUS_2, error]) + params)
    head = HEADER_2 + bytes([device_id]) + (len(payload) + 2).to_bytes(2, "little")
    crc = crc_2(head + payload)
    return head + payload + crc.to_bytes(2, "little")


def instruction_1(device_id: int, code: int, params: bytes = b"") -> bytes:
    """A protocol 1.0 instruction packet (for tests and tools; the backend uses the SDK)."""
    body = bytes([device_id, len(params) + 2, code]) + params
    return HEADER_1 + body + bytes([checksum_1(body)])


class Parser:
    """Splits a byte stream into instruction packets of one protocol; drops bad ones (a bad
    checksum or CRC is ignored, as a servo does)."""

    def __init__(self, protocol: int):
        if protocol not in (1, 2):
            raise ValueError(f"protocol {protocol}: 1 or 2")
        self.protocol = protocol
        self.buffer = bytearray()
        self.dropped = 0  # packets with a bad checksum or CRC

    def feed(self, data: bytes) -> list[Instruction]:
        self.buffer += data
        found = []
        while True:
            packet = self._next()
            if packet is None:
                return found
            if packet is not False:
                found.append(packet)

    def _next(self):
        buf = self.buffer
        header = HEADER_1 if self.protocol == 1 else HEADER_2
        start = buf.find(header)
        if start < 0:
            del buf[: max(0, len(buf) - len(header) + 1)]
            return None
        del buf[:start]
        if self.protocol == 1:
            if len(buf) < 4:
                return None
            length = buf[3]
            total = 4 + length
            if len(buf) < total:
                return None
            body = bytes(buf[2 : total - 1])
            ok = checksum_1(body) == buf[total - 1] and length >= 2
            del buf[:total]
            if not ok:
                self.dropped += 1
                return False
            return Instruction(1, body[0], body[2], body[3:])
        if len(buf) < 7:
            return None
        length = int.from_bytes(buf[5:7], "little")
        total = 7 + length
        if len(buf) < total:
            return None
        packet = bytes(buf[:total])
        del buf[:total]
        if length < 3 or crc_2(packet[:-2]) != int.from_bytes(packet[-2:], "little"):
            self.dropped += 1
            return False
        payload = unstuff(packet[7:-2])
        return Instruction(2, packet[4], payload[0], payload[1:])
