"""MockBus: servos simulated in process, for tests and dry-runs without a serial port.

Each mock servo keeps a control table of raw values (defaults from
``sim2real.servos``) and moves by ``ServoResponse`` (the firmware's PD law on a
DC motor with torque and speed limits), quantized to 4096 ticks per turn. Time
comes only from the injected ``clock``: every transfer first advances the servos
to ``clock()``, so tests that pass a ``ManualClock`` are deterministic.

Faults to inject: a missing servo (``missing_ids``), a servo of the wrong model
(``wrong_models``), an overload (``inject_overload``: hardware error, torque off
until reboot), timeouts (``inject_timeouts``: the next n transfers to a servo get
no answer). Overloads and overheating also arise from the dynamics.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from sim2real.hal.bus import ALERT_BIT, RegisterBus, TransferError
from sim2real.hal.rig import RigJoint
from sim2real.servos.gains import kp_from_register, kv_from_register
from sim2real.servos.models import ServoModel, servo_model
from sim2real.servos.response import ResponseParams, ServoResponse

OVERLOAD_BIT, OVERHEAT_BIT = 0x20, 0x04
#: Status errors: Data Range Error (4), Access Error (7)
DATA_RANGE_ERROR, ACCESS_ERROR = 0x04, 0x07


class ManualClock:
    """A clock that moves only when told to [s]."""

    def __init__(self, start: float = 0.0) -> None:
        self.now = start

    def __call__(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


class MockServo:
    """One simulated servo: raw registers plus motor dynamics."""

    def __init__(self, servo_id: int, model: ServoModel, voltage_v: float, ticks: int) -> None:
        self.model = model
        self.regs = {r.name: (r.default or 0) for r in model.table}
        self.regs["id"] = servo_id
        self.regs["present_input_voltage"] = round(voltage_v * 10)
        self.response = ServoResponse(
            model.spec, voltage_v, ResponseParams(), position_rad=ticks * model.spec.rad_per_tick
        )
        self.regs["goal_position"] = ticks
        self.last_host_time = 0.0
        #: a torque the outside world applies to the shaft [N·m] (gravity, a blocked leg)
        self.external_torque = 0.0
        self._sync_presents()

    @property
    def torque_on(self) -> bool:
        return bool(self.regs["torque_enable"])

    def _sync_presents(self) -> None:
        spec, r = self.model.spec, self.response
        self.regs["present_position"] = round(r.position / spec.rad_per_tick)
        self.regs["present_velocity"] = round(r.velocity / spec.velocity_unit_rad_s)
        load = r.load_fraction
        if "present_load" in self.regs:
            self.regs["present_load"] = max(-1000, min(1000, round(load * 1000)))
        else:
            amps = load * spec.stall_current_a
            self.regs["present_current"] = round(amps / spec.current_unit_a)
        self.regs["present_temperature"] = round(r.temperature)
        self.regs["moving"] = int(
            abs(self.regs["present_velocity"]) > self.regs["moving_threshold"]
        )

    def advance(self, now: float, dt: float) -> None:
        """Advance the dynamics by ``dt`` [s], ending at bus time ``now`` [s]."""
        watchdog = self.regs["bus_watchdog"]
        expiry = self.last_host_time + watchdog * 0.02
        if self.torque_on and watchdog > 0 and now > expiry:
            # the host went silent: move until the watchdog expires, then hold there
            before = max(0.0, expiry - (now - dt))
            self._move(before)
            self.regs["bus_watchdog"] = -1
            self.regs["goal_position"] = self.regs["present_position"]
            dt -= before
        self._move(dt)

    def _move(self, dt: float) -> None:
        if dt <= 0.0:
            return
        goal = None
        if self.torque_on:
            goal = self.regs["goal_position"] * self.model.spec.rad_per_tick
        spec = self.model.spec
        stall = spec.stall_torque_at(self.response.voltage_v)
        kp = kp_from_register(self.regs["position_p_gain"], stall, spec.ticks_per_rev)
        kv = kv_from_register(self.regs["position_d_gain"], stall, spec.ticks_per_rev)
        pwm = self.regs["pwm_limit"] / 885.0
        self.response.step(dt, goal, kp, kv, pwm, self.external_torque)
        shutdown = self.regs["shutdown"]
        if self.torque_on and self.response.overloaded and shutdown & OVERLOAD_BIT:
            self.trip(OVERLOAD_BIT)
        if self.response.temperature > self.regs["temperature_limit"] and shutdown & OVERHEAT_BIT:
            self.trip(OVERHEAT_BIT)
        self._sync_presents()

    def trip(self, bit: int) -> None:
        """A shutdown: latch the hardware error and turn torque off."""
        self.regs["hardware_error_status"] |= bit
        self.regs["torque_enable"] = 0

    @property
    def status_error(self) -> int:
        return ALERT_BIT if self.regs["hardware_error_status"] else 0

    def read(self, address: int, size: int) -> bytes:
        out = bytearray(size)
        for register in self.model.table.covering(address, size):
            data = register.encode(self.regs[register.name])
            for k in range(register.size):
                offset = register.address + k - address
                if 0 <= offset < size:
                    out[offset] = data[k]
        return bytes(out)

    def write(self, address: int, data: bytes) -> int:
        """Write raw bytes; returns the status error (0, or range/access error)."""
        registers = self.model.table.covering(address, len(data))
        updates = {}
        for register in registers:
            start = register.address - address
            if start < 0 or start + register.size > len(data):
                return DATA_RANGE_ERROR
            if register.access.value == "R":
                return ACCESS_ERROR
            if register.area.value == "EEPROM" and self.torque_on:
                return ACCESS_ERROR
            value = register.decode(data[start : start + register.size])
            if not register.in_range(value):
                return DATA_RANGE_ERROR
            updates[register.name] = value
        if "goal_position" in updates:
            lo, hi = self.regs["min_position_limit"], self.regs["max_position_limit"]
            if self.regs["bus_watchdog"] == -1 or not lo <= updates["goal_position"] <= hi:
                return DATA_RANGE_ERROR
        if (
            "torque_enable" in updates
            and updates["torque_enable"]
            and self.regs["hardware_error_status"]
        ):
            return self.status_error  # refused until reboot
        self.regs.update(updates)
        return self.status_error

    def reboot(self) -> None:
        """RAM back to defaults, hardware error cleared, torque off."""
        for register in self.model.table:
            if register.area.value == "RAM" and register.access.value == "RW":
                self.regs[register.name] = register.default or 0
        self.regs["hardware_error_status"] = 0
        self.regs["goal_position"] = self.regs["present_position"]
        self.response.saturated_for = 0.0


@dataclass
class MockBus(RegisterBus):
    """A ServoBus over simulated servos (see the module docstring).

    Attributes:
        missing_ids: ids that never answer.
        wrong_models: id -> the model name that servo really is.
        initial_angles: joint -> starting angle [rad] (default 0 = the zero pose).
    """

    missing_ids: set[int] = field(default_factory=set)
    wrong_models: dict[int, str] = field(default_factory=dict)
    initial_angles: dict[str, float] = field(default_factory=dict)
    clock: Callable[[], float] = time.monotonic

    def __post_init__(self) -> None:
        self.servos: dict[int, MockServo] = {}
        self._timeouts: dict[int, int] = {}
        self._time: float | None = None
        for joint in self.rig.joints:
            model = joint.model
            if joint.servo_id in self.wrong_models:
                model = servo_model(self.wrong_models[joint.servo_id])
            ticks = joint.calibration.rad_to_ticks(self.initial_angles.get(joint.name, 0.0))
            self.servos[joint.servo_id] = MockServo(
                joint.servo_id, model, self.rig.supply_voltage_v, ticks
            )

    # --- fault injection --------------------------------------------------------------

    def inject_overload(self, servo_id: int) -> None:
        self.servos[servo_id].trip(OVERLOAD_BIT)

    def inject_timeouts(self, servo_id: int, count: int) -> None:
        self._timeouts[servo_id] = self._timeouts.get(servo_id, 0) + count

    def servo(self, joint: RigJoint | str) -> MockServo:
        name = joint if isinstance(joint, str) else joint.name
        return self.servos[self.rig.joint(name).servo_id]

    # --- time -------------------------------------------------------------------------

    def _advance(self) -> None:
        now = self.clock()
        if self._time is None:
            self._time = now
        dt = now - self._time
        if dt > 0:
            for servo in self.servos.values():
                servo.advance(now, dt)
            self._time = now

    def _answering(self, servo_id: int) -> MockServo | None:
        """The servo if it answers this transfer (not missing, no pending timeout)."""
        if servo_id in self.missing_ids or servo_id not in self.servos:
            return None
        if self._timeouts.get(servo_id, 0) > 0:
            self._timeouts[servo_id] -= 1
            return None
        return self.servos[servo_id]

    def _heard(self, servo_id: int) -> None:
        if servo_id in self.servos and servo_id not in self.missing_ids:
            self.servos[servo_id].last_host_time = self.clock()

    # --- raw transfers ----------------------------------------------------------------

    def _raw_open(self) -> None:
        self._advance()

    def _raw_close(self) -> None:
        self._advance()

    def _raw_ping(self, servo_id: int) -> tuple[int, int] | None:
        self._advance()
        servo = self._answering(servo_id)
        if servo is None:
            return None
        self._heard(servo_id)
        return servo.regs["model_number"], servo.regs["firmware_version"]

    def _raw_broadcast_ping(self) -> dict[int, tuple[int, int]]:
        self._advance()
        return {
            i: (s.regs["model_number"], s.regs["firmware_version"])
            for i, s in self.servos.items()
            if i not in self.missing_ids
        }

    def _raw_read(self, servo_id: int, address: int, size: int) -> tuple[bytes, int]:
        self._advance()
        servo = self._answering(servo_id)
        if servo is None:
            raise TransferError("no status packet (timeout)", servo_id)
        self._heard(servo_id)
        return servo.read(address, size), servo.status_error

    def _raw_write(self, servo_id: int, address: int, data: bytes) -> int:
        self._advance()
        servo = self._answering(servo_id)
        if servo is None:
            raise TransferError("no status packet (timeout)", servo_id)
        self._heard(servo_id)
        error = servo.write(address, data)
        if servo.regs["id"] != servo_id:  # the ID register was written: it answers elsewhere
            self.servos[servo.regs["id"]] = self.servos.pop(servo_id)
        return error

    def _raw_sync_write(self, address: int, size: int, data: Mapping[int, bytes]) -> None:
        self._advance()
        for servo_id, payload in data.items():
            if servo_id in self.servos and servo_id not in self.missing_ids:
                self._heard(servo_id)
                self.servos[servo_id].write(address, payload)  # no status reply

    def _raw_sync_read(self, address: int, size: int, ids: list[int]) -> dict[int, bytes]:
        self._advance()
        out = {}
        for servo_id in ids:  # like GroupSyncRead: the first silent servo aborts the read
            servo = self._answering(servo_id)
            if servo is None:
                raise TransferError("sync read: a servo did not answer")
            self._heard(servo_id)
            out[servo_id] = servo.read(address, size)
        return out

    def _raw_reboot(self, servo_id: int) -> int:
        self._advance()
        servo = self._answering(servo_id)
        if servo is None:
            raise TransferError("no status packet (timeout)", servo_id)
        servo.reboot()
        self._heard(servo_id)
        return 0


def joint_angle(bus: MockBus, joint: str) -> float:
    """The mock servo's true shaft angle as a joint angle [rad] (unquantized)."""
    rig_joint = bus.rig.joint(joint)
    servo = bus.servo(joint)
    ticks = servo.response.position / servo.model.spec.rad_per_tick
    cal = rig_joint.calibration
    return cal.direction * (ticks - cal.zero_ticks) * cal.rad_per_tick
