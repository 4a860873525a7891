"""A fake serial port for dynamixel_sdk: bytes in, Protocol 2.0 status packets out.

The device behind it is a dict of MockServo register tables (no dynamics unless a
test advances them); it answers PING, READ, WRITE, SYNC_READ, SYNC_WRITE and
REBOOT, and logs every instruction packet so tests can assert on the wire.
"""

from __future__ import annotations

from sim2real.emulator import protocol as p
from sim2real.hal.mock import MockServo
from sim2real.rig import RigConfig


class FakeChain:
    """Servo register tables keyed by id, answering instruction packets."""

    def __init__(self, rig: RigConfig) -> None:
        self.servos = {
            j.servo_id: MockServo(
                j.servo_id, j.model, rig.supply_voltage_v, j.calibration.zero_ticks
            )
            for j in rig.joints
        }
        self.silent: dict[int, int] = {}  # id -> replies to drop
        self.corrupt_next = 0

    def answer(self, packet: p.Packet) -> bytes:
        if not packet.crc_ok:
            return p.status(packet.servo_id, p.CRC_ERROR)
        out = b""
        if packet.inst == p.SYNC_WRITE:
            address = int.from_bytes(packet.params[0:2], "little")
            size = int.from_bytes(packet.params[2:4], "little")
            body = packet.params[4:]
            for k in range(0, len(body), size + 1):
                servo = self.servos.get(body[k])
                if servo:
                    servo.write(address, body[k + 1 : k + 1 + size])
            return b""
        if packet.inst == p.SYNC_READ:
            address = int.from_bytes(packet.params[0:2], "little")
            size = int.from_bytes(packet.params[2:4], "little")
            for servo_id in packet.params[4:]:
                if self._drop(servo_id):
                    break  # a silent servo: the host times out there
                servo = self.servos[servo_id]
                out += p.status(servo_id, servo.status_error, servo.read(address, size))
            return self._maybe_corrupt(out)
        if packet.servo_id == p.BROADCAST_ID and packet.inst == p.PING:
            for servo_id in sorted(self.servos):
                out += self._ping(servo_id)
            return out
        servo = self.servos.get(packet.servo_id)
        if servo is None or self._drop(packet.servo_id):
            return b""
        if packet.inst == p.PING:
            out = self._ping(packet.servo_id)
        elif packet.inst == p.READ:
            address = int.from_bytes(packet.params[0:2], "little")
            size = int.from_bytes(packet.params[2:4], "little")
            out = p.status(packet.servo_id, servo.status_error, servo.read(address, size))
        elif packet.inst == p.WRITE:
            address = int.from_bytes(packet.params[0:2], "little")
            error = servo.write(address, packet.params[2:])
            out = p.status(packet.servo_id, error)
        elif packet.inst == p.REBOOT:
            servo.reboot()
            out = p.status(packet.servo_id, 0)
        else:
            out = p.status(packet.servo_id, p.INSTRUCTION_ERROR)
        return self._maybe_corrupt(out)

    def _ping(self, servo_id: int) -> bytes:
        servo = self.servos[servo_id]
        model = servo.regs["model_number"]
        params = bytes([model & 0xFF, model >> 8, servo.regs["firmware_version"]])
        return p.status(servo_id, servo.status_error, params)

    def _drop(self, servo_id: int) -> bool:
        if self.silent.get(servo_id, 0) > 0:
            self.silent[servo_id] -= 1
            return True
        return False

    def _maybe_corrupt(self, out: bytes) -> bytes:
        if self.corrupt_next and out:
            self.corrupt_next -= 1
            return out[:-1] + bytes([out[-1] ^ 0xFF])
        return out


class FakePort:
    """What dynamixel_sdk's packet handlers call on a PortHandler."""

    def __init__(self, chain: FakeChain, opens: bool = True) -> None:
        self.chain = chain
        self.reader = p.PacketReader()
        self.rx = bytearray()
        self.sent: list[p.Packet] = []
        self.is_using = False
        self.is_open = False
        self.opens = opens
        self.baudrate = 1_000_000
        self.clears = 0

    def openPort(self) -> bool:
        self.is_open = self.opens
        return self.opens

    def closePort(self) -> None:
        self.is_open = False

    def clearPort(self) -> None:
        self.clears += 1
        self.rx.clear()

    def setBaudRate(self, baudrate: int) -> bool:
        self.baudrate = baudrate
        return True

    def getBaudRate(self) -> int:
        return self.baudrate

    def getBytesAvailable(self) -> int:
        return len(self.rx)

    def writePort(self, packet: list[int]) -> int:
        for parsed in self.reader.feed(bytes(packet)):
            self.sent.append(parsed)
            self.rx += self.chain.answer(parsed)
        return len(packet)

    def readPort(self, length: int) -> bytes:
        data = bytes(self.rx[:length])
        del self.rx[:length]
        return data

    def setPacketTimeout(self, packet_length: int) -> None:
        pass

    def setPacketTimeoutMillis(self, msec: float) -> None:
        pass

    def isPacketTimeout(self) -> bool:
        return not self.rx  # every reply is ready at once: nothing left means none is coming

    def instructions(self, inst: int) -> list[p.Packet]:
        return [packet for packet in self.sent if packet.inst == inst]
