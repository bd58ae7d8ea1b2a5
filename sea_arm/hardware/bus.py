"""The servo bus over dynamixel-sdk: ping, register reads and writes, the per-period group read
of the servo and the spring encoder, and the sync write of goals.

Protocol 1.0 has no Sync Read: the group read is a Bulk Read (0x92, MX series). dynamixel-sdk
4.1.0's ``GroupBulkRead`` cannot send it on protocol 1.0 (it calls the protocol 1.0 handler's
``bulkReadTx`` with a fourth argument the handler does not take: a ``TypeError``), so this module
sends the Bulk Read through the handler's own ``bulkReadTx`` and collects each device's status
packet with ``readRx``, which is what ``GroupBulkRead`` does on protocol 2.0. Protocol 2.0 reads
with ``GroupSyncRead`` (the spring encoder device answers at the servo's Present Position
address). Goals go out with ``GroupSyncWrite`` (no status packets, one packet for all servos).
Every failure is a :class:`BusError` naming the device, the register and the SDK's reason.
"""

from __future__ import annotations

import contextlib

from ..errors import SeaArmError

GROUP_READ_RETRIES = 2  # a group read whose status packet is lost is asked again this often
# dynamixel-sdk waits for a status packet twice the adapter's latency timer plus 2 ms and the
# packet's transmit time; 16 ms is the FTDI default the SDK assumes (port_handler.LATENCY_TIMER)
SDK_LATENCY_TIMER_MS = 16.0


def _port(sdk, port: str, latency_timer_ms: float):
    """The SDK's port handler, waiting for status packets as an adapter with a latency timer of
    ``latency_timer_ms`` needs."""

    class Port(sdk.PortHandler):
        def setPacketTimeout(self, packet_length):  # noqa: N802 (the SDK's name)
            self.packet_start_time = self.getCurrentTime()
            self.packet_timeout = self.tx_time_per_byte * packet_length + latency_timer_ms * 2 + 2

    return Port(port)


class BusError(SeaArmError):
    """The bus did not answer as expected."""


class DynamixelBus:
    """One serial port, one protocol. ``open`` / ``close`` or use as a context manager."""

    def __init__(self, port: str, baud: int, protocol: int, timeout_ms: float = 20.0,
                 latency_timer_ms: float = SDK_LATENCY_TIMER_MS):  # fmt: skip
        import dynamixel_sdk as sdk

        if protocol not in (1, 2):
            raise BusError(f"--protocol={protocol!r}: 1 (MX firmware 1.0) or 2 (MX 2.0, X)")
        self.sdk, self.port_name, self.baud, self.protocol = sdk, port, baud, protocol
        self.timeout_ms = timeout_ms
        self.port = _port(sdk, port, latency_timer_ms)
        self.handler = sdk.PacketHandler(float(protocol))
        self.is_open = False
        self.retries = 0  # group reads asked again after a lost status packet

    def open(self) -> DynamixelBus:
        try:
            ok = self.port.setBaudRate(self.baud)  # opens the port at that rate
        except Exception as err:  # pyserial's SerialException and OSError alike
            raise BusError(f"--port={self.port_name!r}: cannot open ({err})") from None
        if not ok:
            raise BusError(f"--baud={self.baud}: not a rate the port supports")
        self.is_open = True
        return self

    def close(self) -> None:
        if self.is_open:
            self.port.closePort()
            self.is_open = False

    def recover(self) -> None:
        """Forget a transaction an interrupt cut short (the SDK marks the port busy from sending
        an instruction until its status packet is in) and drop what is in the input buffer."""
        if self.is_open:
            self.port.is_using = False
            with contextlib.suppress(Exception):
                self.port.clearPort()

    def __enter__(self) -> DynamixelBus:
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    def _check(self, what: str, result: int, error: int = 0) -> None:
        if result != self.sdk.COMM_SUCCESS:
            raise BusError(f"{what}: {self.handler.getTxRxResult(result)}")
        if error:
            raise BusError(f"{what}: {self.handler.getRxPacketError(error)}")

    def ping(self, device_id: int) -> int:
        """The model number of ``device_id``."""
        model, result, error = self.handler.ping(self.port, device_id)
        self._check(f"ping ID {device_id} on {self.port_name}", result, error)
        return model

    def read(self, device_id: int, address: int, size: int) -> int:
        fn = {1: self.handler.read1ByteTxRx, 2: self.handler.read2ByteTxRx,
              4: self.handler.read4ByteTxRx}[size]  # fmt: skip
        value, result, error = fn(self.port, device_id, address)
        self._check(f"read ID {device_id} address {address}", result, error)
        return value

    def write(self, device_id: int, address: int, size: int, value: int) -> None:
        fn = {1: self.handler.write1ByteTxRx, 2: self.handler.write2ByteTxRx,
              4: self.handler.write4ByteTxRx}[size]  # fmt: skip
        result, error = fn(self.port, device_id, address, value)
        self._check(f"write ID {device_id} address {address} = {value}", result, error)

    def read_block(self, asks: list[tuple[int, int, int]]) -> dict[int, bytes]:
        """One group read: ``(ID, address, length)`` each -> ``{ID: bytes}``. A status packet
        lost once (a busy USB adapter or host) is asked for again, ``GROUP_READ_RETRIES`` times;
        ``self.retries`` counts them."""
        for attempt in range(GROUP_READ_RETRIES + 1):
            try:
                return self._read_block(asks)
            except BusError:
                if attempt == GROUP_READ_RETRIES:
                    raise
                self.retries += 1
                self.port.clearPort()
        raise AssertionError("unreachable")

    def _read_block(self, asks: list[tuple[int, int, int]]) -> dict[int, bytes]:
        if self.protocol == 1:
            param = []
            for device_id, address, length in asks:
                param += [length, device_id, address]
            result = self.handler.bulkReadTx(self.port, param, len(param))
            self._check("bulk read", result)
            out = {}
            for device_id, _, length in asks:
                data, result, error = self.handler.readRx(self.port, device_id, length)
                self._check(f"bulk read, ID {device_id}", result, error)
                out[device_id] = bytes(data)
            return out
        addresses = {(a, n) for _, a, n in asks}
        if len(addresses) != 1:
            raise BusError("a protocol 2.0 group read reads one address range of every device")
        ((address, length),) = addresses
        group = self.sdk.GroupSyncRead(self.port, self.handler, address, length)
        for device_id, _, _ in asks:
            group.addParam(device_id)
        result = group.txRxPacket()
        self._check("sync read", result)
        out = {}
        for device_id, _, _ in asks:
            if not group.isAvailable(device_id, address, length):
                raise BusError(f"sync read: no data from ID {device_id}")
            out[device_id] = bytes(group.getData(device_id, address + k, 1) for k in range(length))
        return out

    def write_goals(self, address: int, size: int, goals: dict[int, int]) -> None:
        """Sync write of ``{ID: value}`` at ``address`` (``size`` bytes each)."""
        group = self.sdk.GroupSyncWrite(self.port, self.handler, address, size)
        for device_id, value in goals.items():
            group.addParam(
                device_id, list((value & ((1 << (8 * size)) - 1)).to_bytes(size, "little"))
            )
        result = group.txPacket()
        self._check("sync write", result)
