"""The ServoBus interface (SI units, keyed by joint name) and the register logic shared
by its backends.

``RegisterBus`` implements every ServoBus method on a handful of raw, id-and-bytes
transfers (``_raw_*``) that a backend provides: ``DynamixelBus`` through
dynamixel_sdk, ``MockBus`` in process. Conversions between radians and ticks go
through the rig's ``JointCalibration`` only; transfers are retried a bounded
number of times; a failure names the servo (id and joint) and says what to check;
an Alert bit is turned into a ``ServoFault`` with the decoded Hardware Error Status.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

from sim2real.errors import BusError, SafetyLimitExceeded, ServoFault
from sim2real.rig import RigConfig, RigJoint
from sim2real.servos.control_table import Register
from sim2real.servos.models import POSITION_MODE, servo_model_by_number
from sim2real.servos.status import decode_hardware_error

#: the block read_state reads in one sync read: Present Load/Current (126, 2 bytes),
#: Present Velocity (128, 4) and Present Position (132, 4)
STATE_BLOCK = (126, 10)
#: Present Input Voltage (144, 2) and Present Temperature (146, 1)
HEALTH_BLOCK = (144, 3)
HARDWARE_ERROR_ADDRESS = 70
#: Bus Watchdog (98, 1 byte): reads -1 (0xFF) once it has expired and stopped the servo
BUS_WATCHDOG_ADDRESS = 98
WATCHDOG_EXPIRED = 0xFF
#: what ``configure`` maps into Indirect Data 1..12: Hardware Error Status, the state
#: block, then Bus Watchdog, so that one sync read per cycle also brings every servo's
#: errors and whether its watchdog stopped it
INDIRECT_STATE = (
    HARDWARE_ERROR_ADDRESS,
    *range(STATE_BLOCK[0], STATE_BLOCK[0] + STATE_BLOCK[1]),
    BUS_WATCHDOG_ADDRESS,
)
INDIRECT_ADDRESS_BASE, INDIRECT_DATA_BASE = 168, 224
ALERT_BIT = 0x80


class TransferError(Exception):
    """A raw transfer failed (timeout, corrupt reply). ``servo_id`` when one is known."""

    def __init__(self, message: str, servo_id: int | None = None) -> None:
        super().__init__(message)
        self.servo_id = servo_id


@dataclass(frozen=True)
class ServoInfo:
    """What a ping tells about one servo."""

    servo_id: int
    model_number: int
    firmware: int
    joint: str | None = None

    @property
    def model_name(self) -> str:
        model = servo_model_by_number(self.model_number)
        return model.name if model else f"unknown model {self.model_number}"


@dataclass(frozen=True)
class BusState:
    """One read of every joint, SI units.

    Attributes:
        position: joint angles [rad]. velocity: [rad/s].
        load: delivered torque as a signed fraction of the stall torque (from Present
            Load, or Present Current / stall current).
        stamp_s: the bus clock when the read completed [s].
        errors: Hardware Error Status by joint, when the read brought it (after
            ``configure`` mapped it in through the indirect addresses), else None.
        watchdog_expired: the joints whose Bus Watchdog has expired (the host was silent
            longer than the rig's watchdog_ms: the servo stopped and refuses goals until
            ``rearm_watchdog``), when the read brought it, else None.
    """

    position: dict[str, float]
    velocity: dict[str, float]
    load: dict[str, float]
    stamp_s: float
    errors: dict[str, int] | None = None
    watchdog_expired: tuple[str, ...] | None = None


@dataclass(frozen=True)
class ServoHealth:
    """One servo's health read."""

    joint: str
    servo_id: int
    voltage_v: float
    temperature_c: float
    hardware_error: int

    @property
    def errors(self) -> list[str]:
        return decode_hardware_error(self.hardware_error)


@dataclass
class BusStats:
    """Counters a long run reports: retried and failed transfers."""

    transfers: int = 0
    retries: int = 0
    failures: int = 0
    reboots: int = 0


class ServoBus(Protocol):
    """A bus of servos driving a rig's joints, in SI units."""

    rig: RigConfig

    def open(self) -> None: ...
    def close(self) -> None: ...
    def __enter__(self) -> ServoBus: ...
    def __exit__(self, *exc: object) -> None: ...
    def scan(self, ids: Iterable[int] | None = None) -> list[ServoInfo]: ...
    def ping(self, joint: str) -> ServoInfo | None: ...
    def configure(self) -> None: ...
    def rearm_watchdog(self, joints: Iterable[str]) -> None: ...
    def set_torque(self, enabled: bool, joints: Iterable[str] | None = None) -> None: ...
    def write_targets(self, targets: Mapping[str, float]) -> None: ...
    def read_state(self) -> BusState: ...
    def read_health(self) -> list[ServoHealth]: ...
    def reboot(self, joint: str) -> None: ...


def describe(joint: RigJoint | None, servo_id: int) -> str:
    return f"servo id {servo_id} ({joint.name})" if joint else f"servo id {servo_id}"


@dataclass
class RegisterBus:
    """ServoBus logic over raw transfers; subclasses implement the ``_raw_*`` methods.

    Attributes:
        rig: the rig (ids, models, calibration, limits, gains).
        retries: extra attempts per transfer before it counts as failed.
        clock: monotonic seconds; injected in tests.
    """

    rig: RigConfig
    retries: int = 3
    clock: Callable[[], float] = time.monotonic
    stats: BusStats = field(default_factory=BusStats)
    is_open: bool = False
    #: True once ``configure`` has mapped errors + state into the indirect block
    indirect_state: bool = False

    # --- raw transfers, provided by the backend ---------------------------------------

    def _raw_open(self) -> None:
        raise NotImplementedError

    def _raw_close(self) -> None:
        raise NotImplementedError

    def _raw_clear(self) -> None:
        """Drop whatever is in the receive buffer (a late reply) before a retry."""

    def _raw_ping(self, servo_id: int) -> tuple[int, int] | None:
        """(model number, firmware) or None when nobody answers."""
        raise NotImplementedError

    def _raw_broadcast_ping(self) -> dict[int, tuple[int, int]]:
        raise NotImplementedError

    def _raw_read(self, servo_id: int, address: int, size: int) -> tuple[bytes, int]:
        """(data, status error byte)."""
        raise NotImplementedError

    def _raw_write(self, servo_id: int, address: int, data: bytes) -> int:
        """Write and wait for the status; returns its error byte."""
        raise NotImplementedError

    def _raw_sync_write(self, address: int, size: int, data: Mapping[int, bytes]) -> None:
        raise NotImplementedError

    def _raw_sync_read(self, address: int, size: int, ids: list[int]) -> dict[int, bytes]:
        raise NotImplementedError

    def _raw_reboot(self, servo_id: int) -> int:
        raise NotImplementedError

    # --- open / close -----------------------------------------------------------------

    def open(self) -> None:
        if not self.is_open:
            self._raw_open()
            self.is_open = True

    def close(self) -> None:
        if self.is_open:
            self._raw_close()
            self.is_open = False

    def __enter__(self) -> RegisterBus:
        self.open()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- retries and faults -----------------------------------------------------------

    def _retry(self, what: str, call: Callable[[], object], servo_id: int | None = None) -> object:
        last: TransferError | None = None
        for attempt in range(self.retries + 1):
            self.stats.transfers += 1
            if attempt:
                self.stats.retries += 1
                self._raw_clear()
            try:
                return call()
            except TransferError as exc:
                last = exc
        self.stats.failures += 1
        assert last is not None
        failed = last.servo_id if last.servo_id is not None else servo_id
        if failed is None:
            raise BusError(f"{what} failed after {self.retries + 1} attempts: {last}")
        joint = self.rig.by_id(failed)
        raise BusError(
            f"{describe(joint, failed)}: {what} failed after {self.retries + 1} attempts "
            f"({last}); check its cable, power and id, then run `sim2real hw scan`"
        )

    def _check_alert(self, servo_id: int, error: int) -> None:
        if error & ALERT_BIT:
            data, _ = self._raw_read(servo_id, HARDWARE_ERROR_ADDRESS, 1)
            raise self._fault(servo_id, data[0])

    def _fault(self, servo_id: int, bits: int) -> ServoFault:
        joint = self.rig.by_id(servo_id)
        names = ", ".join(decode_hardware_error(bits)) or f"hardware error 0x{bits:02x}"
        return ServoFault(
            servo_id,
            bits,
            f"{describe(joint, servo_id)}: {names}; its torque is off until a reboot. Check "
            "for a blocked joint, supply voltage and temperature, then `sim2real hw reboot`.",
        )

    def peek(self, servo_id: int, register: Register) -> int:
        """Read one register of any servo by id (with retries, no Alert check)."""
        data, _ = self._retry(
            f"reading {register.name}",
            lambda: self._raw_read(servo_id, register.address, register.size),
            servo_id,
        )
        return register.decode(data)

    def poke(self, servo_id: int, register: Register, value: int) -> int:
        """Write one register of any servo by id (with retries); returns the status error."""
        return int(
            self._retry(
                f"writing {register.name}",
                lambda: self._raw_write(servo_id, register.address, register.encode(value)),
                servo_id,
            )
        )

    def answers(self, servo_id: int) -> bool:
        """Whether ``servo_id`` answers a ping."""
        return self._raw_ping(servo_id) is not None

    def read_register(self, joint: RigJoint, name: str) -> int:
        register = joint.model.table[name]
        data, error = self._retry(
            f"reading {name}",
            lambda: self._raw_read(joint.servo_id, register.address, register.size),
            joint.servo_id,
        )
        self._check_alert(joint.servo_id, error)
        return register.decode(data)

    def write_register(self, joint: RigJoint, name: str, value: int) -> None:
        register = joint.model.table[name]
        if not register.in_range(value):
            raise ValueError(
                f"{describe(joint, joint.servo_id)}: {name} = {value} is outside "
                f"[{register.low}, {register.high}]"
            )
        error = self._retry(
            f"writing {name}",
            lambda: self._raw_write(joint.servo_id, register.address, register.encode(value)),
            joint.servo_id,
        )
        self._check_alert(joint.servo_id, int(error))
        if error & 0x7F:
            raise BusError(
                f"{describe(joint, joint.servo_id)}: writing {name} = {value} was refused "
                f"(status error 0x{error:02x}: {_status_error_text(int(error))})"
            )

    # --- discovery --------------------------------------------------------------------

    def scan(self, ids: Iterable[int] | None = None) -> list[ServoInfo]:
        """Servos that answer: a broadcast ping, or a ping of each of ``ids``."""
        if ids is None:
            found = self._raw_broadcast_ping()
        else:
            found = {}
            for servo_id in ids:
                answer = self._raw_ping(servo_id)
                if answer is not None:
                    found[servo_id] = answer
        return [
            ServoInfo(i, model, fw, j.name if (j := self.rig.by_id(i)) else None)
            for i, (model, fw) in sorted(found.items())
        ]

    def ping(self, joint: str) -> ServoInfo | None:
        rig_joint = self.rig.joint(joint)
        for _ in range(self.retries + 1):
            answer = self._raw_ping(rig_joint.servo_id)
            if answer is not None:
                return ServoInfo(rig_joint.servo_id, answer[0], answer[1], joint)
            self.stats.retries += 1
            self._raw_clear()
        return None

    def missing(self) -> list[RigJoint]:
        """Rig joints whose servo does not answer a ping."""
        return [j for j in self.rig.joints if self.ping(j.name) is None]

    # --- configuration ----------------------------------------------------------------

    def configure(self) -> None:
        """Write return delay, operating mode, limits, gains and the bus watchdog.

        Torque goes off first: EEPROM items are writable only with torque off.
        """
        self.set_torque(False)
        rig = self.rig
        for joint in rig.joints:
            lo, hi = joint.limit_ticks
            self.write_register(joint, "return_delay_time", rig.return_delay_us // 2)
            self.write_register(joint, "operating_mode", POSITION_MODE)
            # direction is applied on the host (calibration), never in Drive Mode
            self.write_register(joint, "drive_mode", 0)
            self.write_register(joint, "min_position_limit", lo)
            self.write_register(joint, "max_position_limit", hi)
            self.write_register(joint, "status_return_level", 2)
            self._write_ram_settings(joint)
        self.indirect_state = True

    def _write_ram_settings(self, joint: RigJoint) -> None:
        gains = self.rig.gains
        self.write_register(joint, "position_p_gain", gains.position_p)
        self.write_register(joint, "position_i_gain", gains.position_i)
        self.write_register(joint, "position_d_gain", gains.position_d)
        self.write_register(joint, "profile_velocity", gains.profile_velocity)
        self.write_register(joint, "profile_acceleration", gains.profile_acceleration)
        self.rearm_watchdog([joint.name])
        # map Hardware Error Status, the state block and Bus Watchdog into Indirect Data
        block = b"".join(a.to_bytes(2, "little") for a in INDIRECT_STATE)
        error = self._retry(
            "writing the indirect addresses",
            lambda: self._raw_write(joint.servo_id, INDIRECT_ADDRESS_BASE, block),
            joint.servo_id,
        )
        self._check_alert(joint.servo_id, int(error))
        if error & 0x7F:
            raise BusError(
                f"{describe(joint, joint.servo_id)}: indirect addresses refused (status error "
                f"0x{error:02x}: {_status_error_text(int(error))})"
            )

    def rearm_watchdog(self, joints: Iterable[str]) -> None:
        """Clear an expired Bus Watchdog (write 0) and arm it again (the rig's watchdog_ms)."""
        for name in joints:
            joint = self.rig.joint(name)
            self.write_register(joint, "bus_watchdog", 0)
            self.write_register(joint, "bus_watchdog", self.rig.watchdog_ms // 20)

    def set_torque(self, enabled: bool, joints: Iterable[str] | None = None) -> None:
        """Torque on or off, for every joint (default) in one sync write."""
        chosen = [self.rig.joint(n) for n in joints] if joints is not None else self.rig.joints
        register = chosen[0].model.table["torque_enable"]
        data = {j.servo_id: register.encode(int(enabled)) for j in chosen}
        self._retry(
            "torque enable",
            lambda: self._raw_sync_write(register.address, register.size, data),
        )

    # --- the control loop's I/O -------------------------------------------------------

    def write_targets(self, targets: Mapping[str, float]) -> None:
        """Goal positions [rad] by joint, sent as one sync write.

        Raises:
            SafetyLimitExceeded: a target is not finite or lies outside the rig's limits
                (clamping is the deploy loop's job, in one place; the bus only refuses).
        """
        data: dict[int, bytes] = {}
        register: Register | None = None
        for name, angle in targets.items():
            joint = self.rig.joint(name)
            if not math.isfinite(angle) or not (
                joint.min_rad - 1e-9 <= angle <= joint.max_rad + 1e-9
            ):
                raise SafetyLimitExceeded(
                    f"{describe(joint, joint.servo_id)}: target {angle} rad is outside "
                    f"[{joint.min_rad}, {joint.max_rad}]; clamp targets before writing them"
                )
            register = joint.model.table["goal_position"]
            data[joint.servo_id] = register.encode(joint.calibration.rad_to_ticks(angle))
        if register is None:
            return
        self._retry(
            "goal position sync write",
            lambda: self._raw_sync_write(register.address, register.size, data),
        )

    def _sync_read(self, address: int, size: int, what: str) -> dict[int, bytes]:
        ids = list(self.rig.ids)
        try:
            return self._retry(what, lambda: self._raw_sync_read(address, size, ids))
        except BusError as exc:
            silent = self.missing()
            if silent and len(silent) == len(self.rig.joints):
                raise BusError(
                    f"{what}: no servo answers at all; check the USB cable and the U2D2, that "
                    "the servos are powered, and the baud rate (`sim2real hw scan --all-bauds`)"
                ) from exc
            if silent:
                names = ", ".join(describe(j, j.servo_id) for j in silent)
                raise BusError(
                    f"{what}: no answer from {names}; check their cables and power (one "
                    "silent servo fails the whole sync read)"
                ) from exc
            raise

    def read_state(self) -> BusState:
        """Positions [rad], velocities [rad/s] and loads of every joint, one sync read.

        After ``configure`` the read goes through the indirect block and also brings
        each servo's Hardware Error Status (``BusState.errors``).
        """
        if self.indirect_state:
            raw = self._sync_read(INDIRECT_DATA_BASE, len(INDIRECT_STATE), "state sync read")
            errors = {j.name: raw[j.servo_id][0] for j in self.rig.joints}
            blocks = {i: data[1:] for i, data in raw.items()}
            expired = tuple(
                j.name for j in self.rig.joints if raw[j.servo_id][-1] == WATCHDOG_EXPIRED
            )
        else:
            address, size = STATE_BLOCK
            blocks = self._sync_read(address, size, "state sync read")
            errors = expired = None
        position, velocity, load = {}, {}, {}
        for joint in self.rig.joints:
            data = blocks[joint.servo_id]
            cal, spec = joint.calibration, joint.model.spec
            effort = int.from_bytes(data[0:2], "little", signed=True)
            velocity_counts = int.from_bytes(data[2:6], "little", signed=True)
            ticks = int.from_bytes(data[6:10], "little", signed=True)
            if spec.current_unit_a is None:
                fraction = effort / 1000.0  # Present Load, 0.1 % of the maximum torque
            else:
                fraction = effort * spec.current_unit_a / spec.stall_current_a
            position[joint.name] = cal.ticks_to_rad(ticks)
            velocity[joint.name] = cal.velocity_to_rad_s(velocity_counts)
            load[joint.name] = cal.effort_sign(fraction)
        return BusState(position, velocity, load, self.clock(), errors, expired)

    def read_health(self) -> list[ServoHealth]:
        """Voltage, temperature and Hardware Error Status of every servo (two sync reads)."""
        address, size = HEALTH_BLOCK
        raw = self._sync_read(address, size, "health sync read")
        errors = self._sync_read(HARDWARE_ERROR_ADDRESS, 1, "hardware error sync read")
        return [
            ServoHealth(
                joint=j.name,
                servo_id=j.servo_id,
                voltage_v=int.from_bytes(raw[j.servo_id][0:2], "little") / 10.0,
                temperature_c=float(raw[j.servo_id][2]),
                hardware_error=errors[j.servo_id][0],
            )
            for j in self.rig.joints
        ]

    def read_errors(self) -> dict[str, int]:
        """Hardware Error Status of every joint's servo, one 1-byte sync read.

        The SDK's sync read drops each reply's error byte (and its Alert bit), so a
        loop that must stop within one cycle of a shutdown reads address 70 itself.
        """
        raw = self._sync_read(HARDWARE_ERROR_ADDRESS, 1, "hardware error sync read")
        return {j.name: raw[j.servo_id][0] for j in self.rig.joints}

    def fault_from_errors(self, errors: Mapping[str, int]) -> ServoFault | None:
        """A ServoFault for the first joint with a hardware error, or None."""
        for name, bits in errors.items():
            if bits:
                return self._fault(self.rig.joint(name).servo_id, bits)
        return None

    def torque_states(self) -> dict[str, bool | None]:
        """Torque Enable read back from each servo; None where the servo did not answer."""
        states: dict[str, bool | None] = {}
        for joint in self.rig.joints:
            register = joint.model.table["torque_enable"]
            try:
                data, _ = self._raw_read(joint.servo_id, register.address, register.size)
                states[joint.name] = bool(data[0])
            except TransferError:
                states[joint.name] = None
        return states

    def raise_on_fault(self, health: list[ServoHealth]) -> None:
        """Raise a ServoFault for the first servo in ``health`` with a hardware error."""
        for item in health:
            if item.hardware_error:
                raise self._fault(item.servo_id, item.hardware_error)

    def reboot(self, joint: str) -> None:
        """Reboot one servo (clears a shutdown) and restore its RAM settings; torque stays off."""
        rig_joint = self.rig.joint(joint)
        self._retry("reboot", lambda: self._raw_reboot(rig_joint.servo_id), rig_joint.servo_id)
        self.stats.reboots += 1
        self._write_ram_settings(rig_joint)


_STATUS_ERRORS = {
    1: "result fail",
    2: "instruction error",
    3: "CRC error",
    4: "data range error",
    5: "data length error",
    6: "data limit error",
    7: "access error (EEPROM is locked while torque is on, or the item is read-only)",
}


def _status_error_text(error: int) -> str:
    return _STATUS_ERRORS.get(error & 0x7F, "unknown error")
