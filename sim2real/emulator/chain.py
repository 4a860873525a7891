"""A daisy chain of virtual X-series servos answering Protocol 2.0 instruction packets.

``VirtualChain.handle(packet)`` returns the status packets the servos send back,
each with the id of the servo that sends it, so that the server can delay them by
that servo's Return Delay Time and the bytes' time on the wire. Behaviour, from
the ROBOTIS e-Manual (Protocol 2.0): broadcast (0xFE) writes get no reply; a
broadcast PING gets one reply per servo in id order; Status Return Level 0
answers only PING, 1 also READ and the sync/bulk reads, 2 everything; a packet
with a bad CRC is answered with a CRC Error, an unknown instruction with an
Instruction Error, wrong parameter lengths with a Data Length Error. The
registers and their rules are ``sim2real.servos.device.ServoDevice``'s.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from sim2real.emulator import protocol as p
from sim2real.servos.device import ServoDevice
from sim2real.servos.status import error_code

#: the CLEAR instruction's parameters that clear the multi-turn count
CLEAR_MULTI_TURN = bytes([0x01, 0x44, 0x58, 0x4C, 0x22])


@dataclass(frozen=True)
class Reply:
    """One status packet and the servo that sends it (None for a combined fast reply)."""

    servo_id: int | None
    data: bytes


def _u16(data: bytes, offset: int) -> int:
    return data[offset] | (data[offset + 1] << 8)


class VirtualChain:
    """Servos by id, and the instruction set that drives them."""

    def __init__(self, devices: Iterable[ServoDevice]) -> None:
        self.devices: dict[int, ServoDevice] = {d.servo_id: d for d in devices}
        self.pending: dict[int, tuple[int, bytes]] = {}  # REG_WRITE, per id
        self.counts: dict[str, int] = {"packets": 0, "crc_errors": 0, "replies": 0}

    def __getitem__(self, servo_id: int) -> ServoDevice:
        return self.devices[servo_id]

    def _rekey(self) -> None:
        """After a write to an ID register, each servo answers at its new id."""
        if any(i != d.servo_id for i, d in self.devices.items()):
            self.devices = {d.servo_id: d for d in self.devices.values()}

    def heard(self, servo_ids: Iterable[int], now: float) -> None:
        for servo_id in servo_ids:
            if servo_id in self.devices:
                self.devices[servo_id].heard(now)

    # --- dispatch ---------------------------------------------------------------------

    def handle(self, packet: p.Packet, now: float) -> list[Reply]:
        """The replies to one instruction packet received at bus time ``now`` [s]."""
        self.counts["packets"] += 1
        target = packet.servo_id
        if not packet.crc_ok:
            self.counts["crc_errors"] += 1
            device = self.devices.get(target)
            return [self._status(device, p.CRC_ERROR)] if device else []
        if target == p.BROADCAST_ID:
            replies = self._broadcast(packet, now)
        else:
            device = self.devices.get(target)
            if device is None:
                return []
            device.heard(now)
            replies = self._unicast(device, packet)
        self._rekey()
        self.counts["replies"] += len(replies)
        return replies

    def _status(self, device: ServoDevice, error: int, params: bytes = b"") -> Reply:
        return Reply(
            device.servo_id, p.status(device.servo_id, error | device.status_error, params)
        )

    def _answers(self, device: ServoDevice, inst: int) -> bool:
        level = device.regs["status_return_level"]
        if inst == p.PING:
            return True
        if inst == p.READ:
            return level >= 1
        return level >= 2

    def _unicast(self, device: ServoDevice, packet: p.Packet) -> list[Reply]:
        inst, params = packet.inst, packet.params
        error, data = 0, b""
        if inst == p.PING:
            if params:
                error = p.DATA_LENGTH_ERROR
            else:
                data = self._ping_params(device)
        elif inst == p.READ:
            if len(params) != 4:
                error = p.DATA_LENGTH_ERROR
            else:
                address, size = _u16(params, 0), _u16(params, 2)
                if address + size > device.model.table.size:
                    error = p.DATA_RANGE_ERROR
                else:
                    data = device.read(address, size)
        elif inst in (p.WRITE, p.REG_WRITE):
            if len(params) < 3:
                error = p.DATA_LENGTH_ERROR
            elif inst == p.WRITE:
                error = error_code(device.write(_u16(params, 0), params[2:]))
            else:
                error, _ = device.check_write(_u16(params, 0), params[2:])
                if not error:
                    self.pending[device.servo_id] = (_u16(params, 0), params[2:])
                    device.regs["registered_instruction"] = 1
        elif inst == p.ACTION:
            self._action(device)
        elif inst == p.FACTORY_RESET:
            error = self._factory_reset_error(device, params)
            if not error:  # the servo answers with its old id, then resets
                reply = self._status(device, 0)
                device.factory_defaults(
                    keep_id=params[0] in (0x01, 0x02), keep_baud=params[0] == 0x02
                )
                return [reply] if self._answers(device, inst) else []
        elif inst == p.REBOOT:
            reply = self._status(device, 0)
            device.reboot()
            return [reply] if self._answers(device, inst) else []
        elif inst == p.CLEAR:
            error = self._clear(device, params)
        else:
            error = p.INSTRUCTION_ERROR
        if not self._answers(device, inst):
            return []
        return [self._status(device, error, data)]

    def _ping_params(self, device: ServoDevice) -> bytes:
        model = device.regs["model_number"]
        return bytes([model & 0xFF, model >> 8, device.regs["firmware_version"]])

    def _action(self, device: ServoDevice) -> None:
        if device.servo_id in self.pending:
            address, data = self.pending.pop(device.servo_id)
            device.write(address, data)
            device.regs["registered_instruction"] = 0

    def _factory_reset_error(self, device: ServoDevice, params: bytes) -> int:
        if len(params) != 1:
            return p.DATA_LENGTH_ERROR
        if params[0] not in (0x01, 0x02, 0xFF):
            return p.DATA_RANGE_ERROR
        return p.ACCESS_ERROR if device.torque_on else 0

    def _clear(self, device: ServoDevice, params: bytes) -> int:
        if bytes(params) != CLEAR_MULTI_TURN:
            return p.DATA_RANGE_ERROR
        if device.regs["moving"]:
            return p.RESULT_FAIL  # e-Manual: CLEAR is refused while the servo moves
        turn = device.model.spec.ticks_per_rev
        device.response.position %= turn * device.model.spec.rad_per_tick
        device._sync_presents()
        return 0

    # --- broadcast --------------------------------------------------------------------

    def _broadcast(self, packet: p.Packet, now: float) -> list[Reply]:
        inst, params = packet.inst, packet.params
        ordered = [self.devices[i] for i in sorted(self.devices)]
        if inst == p.PING:
            self.heard(self.devices, now)
            return [self._status(d, 0, self._ping_params(d)) for d in ordered]
        if inst in (p.SYNC_READ, p.FAST_SYNC_READ):
            if len(params) < 5:
                return []
            address, size, ids = _u16(params, 0), _u16(params, 2), list(params[4:])
            self.heard(ids, now)
            return self._reads(inst == p.FAST_SYNC_READ, [(i, address, size) for i in ids])
        if inst in (p.BULK_READ, p.FAST_BULK_READ):
            if len(params) % 5:
                return []
            items = [
                (params[k], _u16(params, k + 1), _u16(params, k + 3))
                for k in range(0, len(params), 5)
            ]
            self.heard([i for i, _, _ in items], now)
            return self._reads(inst == p.FAST_BULK_READ, items)
        if inst == p.SYNC_WRITE:
            if len(params) < 4:
                return []
            address, size = _u16(params, 0), _u16(params, 2)
            body = params[4:]
            for k in range(0, len(body) - size, size + 1):
                device = self.devices.get(body[k])
                if device:
                    device.heard(now)
                    device.write(address, body[k + 1 : k + 1 + size])
            return []
        if inst == p.BULK_WRITE:
            k = 0
            while k + 5 <= len(params):
                servo_id, address, size = params[k], _u16(params, k + 1), _u16(params, k + 3)
                device = self.devices.get(servo_id)
                if device:
                    device.heard(now)
                    device.write(address, params[k + 5 : k + 5 + size])
                k += 5 + size
            return []
        if inst == p.WRITE and len(params) >= 3:
            for device in ordered:
                device.heard(now)
                device.write(_u16(params, 0), params[2:])
            return []
        if inst == p.ACTION:
            for device in ordered:
                self._action(device)
            return []
        if inst == p.REBOOT:
            for device in ordered:
                device.reboot()
        return []

    def _reads(self, fast: bool, items: list[tuple[int, int, int]]) -> list[Reply]:
        """Replies of a (fast) sync or bulk read, in the order the ids were listed.

        A servo that is absent ends the chain of replies there, as on a real bus.
        """
        present = []
        for servo_id, address, size in items:
            device = self.devices.get(servo_id)
            if device is None or device.regs["status_return_level"] < 1:
                break
            present.append((device, address, size))
        if not fast:
            return [self._status(d, 0, d.read(a, n)) for d, a, n in present]
        if not present:
            return []
        return [Reply(None, _fast_reply(present))]


def _fast_reply(items: list[tuple[ServoDevice, int, int]]) -> bytes:
    """One status packet from 0xFE: per servo [ERR, ID, data, CRC], unstuffed.

    Each servo's CRC covers the packet up to its data; the last one is the packet's.
    """
    length = 1 + sum(size + 4 for _, _, size in items)
    packet = bytearray(p.HEADER + bytes([p.BROADCAST_ID, length & 0xFF, length >> 8, p.STATUS]))
    for device, address, size in items:
        packet += bytes([device.status_error, device.servo_id]) + device.read(address, size)
        crc = p.crc16(bytes(packet))
        packet += bytes([crc & 0xFF, crc >> 8])
    return bytes(packet)
