"""Bringing servos up by id and baud, before (or while) a rig file applies to them.

A servo leaves the factory as ID 1 at 57,600 bit/s (e-Manual, X-series control table:
ID and Baud Rate defaults). ``setup_servo`` finds the one servo to set up at any baud
the SDK can open, turns its torque off, writes ID then Baud Rate (both EEPROM, so torque
off first; the baud last, since the servo talks at the new rate after that write),
reconnects at the new baud and reads model, firmware, ID and Baud Rate back.

Several servos on one bus: a rig is built by adding one factory servo at a time to a
chain whose servos are already set up (ids 1..k at the rig's baud). ``expected`` names,
per baud, the ids that may answer there without counting as "the new servo"; the new
one is the only other servo that answers anywhere. A factory ID 1 at 57,600 and the
rig's ID 1 at 1 Mbps do not collide: a servo decodes only packets at its own baud.
Refused (``ConfigError``, exit 2): two unexpected servos answer at one baud, or the
replies to a broadcast ping are corrupt (two servos with one id garble each other).

Bauds are searched in ``search_order``: the target first, then the factory rate, then
the others, fastest first (a broadcast ping waits ~3 ms per possible id plus the bytes'
time: ~0.8 s at 1 Mbps, ~3.7 s at 9,600). The search stops at the first baud where an
unexpected servo answers: a second new servo at a slower baud is not seen (the
verification at the target baud would still see an id clash there).

``open_at(baud)`` opens a bus (a ``RegisterBus`` backend) at that baud; the raw
instructions used beyond ``ServoBus`` are ``_raw_census``, ``_raw_reboot`` and
``_raw_factory_reset`` (``RawBus``). Nothing here has touched a real servo: the rules
come from the e-Manual and were run against MockBus and the virtual chain
(firmware_notes/ids-and-baud.md).
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

from sim2real.errors import BusError, ConfigError
from sim2real.hal.provisioning import answers_within, await_answer, torque_off_id, write_id
from sim2real.hal.types import ServoBus, TransferError
from sim2real.servos.control_table import Register
from sim2real.servos.models import BAUD_RATES, XL430_W250, baud_code, servo_model_by_number
from sim2real.servos.status import error_code, status_error_text

#: rates of the Baud Rate table that dynamixel_sdk cannot open, and why
SKIPPED_BAUDS: dict[int, str] = {
    4_500_000: "dynamixel_sdk's PortHandler cannot set it (its getCFlagBaud lists rates up "
    "to 4,000,000 bit/s only; pyserial on Linux has no such termios rate)",
}
#: what a servo is as shipped (e-Manual: ID default 1, Baud Rate default 1 = 57,600)
FACTORY_ID, FACTORY_BAUD = 1, 57_600
#: FACTORY_RESET options (e-Manual, Protocol 2.0, Factory Reset)
RESET_ALL, RESET_KEEP_ID, RESET_KEEP_ID_AND_BAUD = 0xFF, 0x01, 0x02
#: the registers bring-up reads and writes sit at the same addresses on every X servo
X_TABLE = XL430_W250.table


class RawBus(ServoBus, Protocol):
    """A ServoBus with the raw instructions bring-up needs (DynamixelBus, MockBus)."""

    def _raw_census(self) -> tuple[dict[int, tuple[int, int]], bool]: ...
    def _raw_reboot(self, servo_id: int) -> int: ...
    def _raw_factory_reset(self, servo_id: int, option: int) -> int: ...


OpenAt = Callable[[int], contextlib.AbstractContextManager[Any]]
"""Opens a bus at a baud [bit/s]; the bus it yields is a ``RawBus``."""


def openable_bauds() -> list[int]:
    """The Baud Rate table's rates that the SDK can open [bit/s], ascending."""
    return sorted(b for b in BAUD_RATES.values() if b not in SKIPPED_BAUDS)


def search_order(target: int) -> list[int]:
    """Bauds to look for a servo at: ``target``, the factory rate, the rest fastest first."""
    first = [target] if target in openable_bauds() else []
    first += [FACTORY_BAUD] if target != FACTORY_BAUD else []
    return first + sorted((b for b in openable_bauds() if b not in first), reverse=True)


@dataclass(frozen=True)
class Sighting:
    """A servo that answered a ping: its id, model number, firmware and baud [bit/s]."""

    servo_id: int
    model_number: int
    firmware: int
    baud: int

    @property
    def model(self) -> str:
        model = servo_model_by_number(self.model_number)
        return model.name if model else f"unknown model {self.model_number}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "id": self.servo_id,
            "model": self.model,
            "model_number": self.model_number,
            "firmware": self.firmware,
            "baud": self.baud,
        }


@dataclass(frozen=True)
class Census:
    """Who answered a broadcast ping at one baud, and whether some replies were corrupt."""

    baud: int
    servos: tuple[Sighting, ...]
    garbled: bool


def take_census(bus: RawBus, baud: int, tries: int = 2) -> Census:
    """A broadcast ping at ``baud``; asked again (up to ``tries``) while replies are corrupt,
    so that one noisy reply does not pass for a collision."""
    found: dict[int, tuple[int, int]] = {}
    garbled = False
    for _ in range(tries):
        try:
            found, garbled = bus._raw_census()
        except TransferError:
            found, garbled = {}, True
        if not garbled:
            break
    servos = tuple(Sighting(i, m, fw, baud) for i, (m, fw) in sorted(found.items()))
    return Census(baud, servos, garbled)


@dataclass
class ScanResult:
    """``scan_bauds``: servos found, and per baud what went wrong (never losing the rest)."""

    servos: list[Sighting] = field(default_factory=list)
    errors: list[dict[str, Any]] = field(default_factory=list)


def scan_bauds(
    open_at: OpenAt, bauds: list[int], on_found: Callable[[Sighting], None] | None = None
) -> ScanResult:
    """A census at each of ``bauds``; a baud whose port will not open or whose replies are
    corrupt is reported in ``errors`` and the scan goes on."""
    result = ScanResult()
    for baud in bauds:
        try:
            with open_at(baud) as bus:
                census = take_census(bus, baud)
        except BusError as exc:
            result.errors.append({"baud": baud, "error": str(exc)})
            continue
        if census.garbled:
            result.errors.append({"baud": baud, "error": _garbled_text(baud)})
        for sighting in census.servos:
            result.servos.append(sighting)
            if on_found is not None:
                on_found(sighting)
    return result


def _garbled_text(baud: int) -> str:
    return (
        f"corrupt replies to a broadcast ping at {baud} bit/s: two or more servos there "
        "share an id and answer at once (or the line is noisy)"
    )


def find_lone_servo(
    open_at: OpenAt, bauds: list[int], expected: Mapping[int, Collection[int]] | None = None
) -> Sighting:
    """The one servo that answers where ``expected`` (baud -> ids) says none should.

    Raises:
        ConfigError: more than one unexpected servo, or corrupt replies (a collision).
        BusError: none found at any of ``bauds``.
    """
    expected = expected or {}
    errors: list[str] = []
    for baud in bauds:
        try:
            with open_at(baud) as bus:
                census = take_census(bus, baud)
        except BusError as exc:
            errors.append(f"{baud}: {exc}")
            continue
        extra = [s for s in census.servos if s.servo_id not in expected.get(baud, ())]
        if census.garbled:
            seen = ", ".join(f"id {s.servo_id}" for s in census.servos) or "no clean reply"
            raise ConfigError(
                f"more than one servo is connected: {_garbled_text(baud)} ({seen}). Connect "
                "only the servo to set up (and the ones already set up), then run it again"
            )
        if len(extra) > 1:
            ids = ", ".join(str(s.servo_id) for s in extra)
            raise ConfigError(
                f"more than one servo is connected: ids {ids} answer at {baud} bit/s. Connect "
                "only the servo to set up (and the ones already set up), then run it again"
            )
        if extra:
            return extra[0]
    skipped = ", ".join(str(b) for b in SKIPPED_BAUDS)
    raise BusError(
        f"no servo to set up answers at {', '.join(map(str, bauds))} bit/s (skipped: "
        f"{skipped}, which the SDK cannot open)"
        + (f"; errors: {'; '.join(errors)}" if errors else "")
        + ". Check that it is plugged in and powered (its LED blinks once at power-on)"
    )


@dataclass(frozen=True)
class SetupReport:
    """What ``setup_servo`` found, wrote and read back."""

    found: Sighting
    servo_id: int
    baud: int
    model: str
    model_number: int
    firmware: int
    written: dict[str, int]
    answered_after_s: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "found": self.found.as_dict(),
            "id": self.servo_id,
            "baud": self.baud,
            "model": self.model,
            "model_number": self.model_number,
            "firmware": self.firmware,
            "written": dict(self.written),
            "answered_after_s": round(self.answered_after_s, 3),
        }


def _peek(bus: RawBus, servo_id: int, name: str) -> int:
    return bus.peek(servo_id, X_TABLE[name])


def write_baud(bus: RawBus, servo_id: int, baud: int) -> None:
    """Write Baud Rate (torque must be off). The e-Manual does not say at which rate the
    status of that write goes out; a failed transfer is taken as "maybe written" and the
    caller verifies at the new rate.

    Raises:
        BusError: the servo refused the write (its status error).
    """
    try:
        error = bus.poke(servo_id, X_TABLE["baud_rate"], baud_code(baud))
    except BusError:
        return
    if error_code(error):
        raise BusError(
            f"servo id {servo_id}: writing Baud Rate {baud} refused (status 0x{error:02x}: "
            f"{status_error_text(error)})",
            servo_id=servo_id,
        )


def verify(
    bus: RawBus, servo_id: int, baud: int, clock: Callable[[], float], what: str
) -> tuple[int, int, float]:
    """Wait (bounded) for ``servo_id`` to answer at ``baud`` and read ID and Baud Rate back.

    Returns:
        (model number, firmware, how long it took to answer [s]).

    Raises:
        BusError: it stays silent, or ID / Baud Rate read back other than written.
    """
    took = await_answer(bus, servo_id, clock, what)
    got_id, got_code = _peek(bus, servo_id, "id"), _peek(bus, servo_id, "baud_rate")
    if got_id != servo_id or BAUD_RATES.get(got_code) != baud:
        raise BusError(
            f"servo id {servo_id}: reads ID {got_id}, Baud Rate code {got_code} after id "
            f"{servo_id}, {baud} bit/s (code {baud_code(baud)}) were written",
            servo_id=servo_id,
        )
    return _peek(bus, servo_id, "model_number"), _peek(bus, servo_id, "firmware_version"), took


def setup_servo(
    open_at: OpenAt,
    servo_id: int,
    baud: int,
    expected: Mapping[int, Collection[int]] | None = None,
    model_number: int | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> SetupReport:
    """Find the lone new servo, give it ``servo_id`` and ``baud``, verify (module docstring).

    ``model_number``: the model it must be (the rig's), checked after the write.

    Raises:
        ConfigError: more than one servo, ``servo_id`` taken at ``baud``, wrong model.
        BusError: no servo found, a write refused, or the read-back differs.
    """
    if baud not in openable_bauds():
        raise ConfigError(f"--baud {baud}: pick one of {openable_bauds()} bit/s")
    expected = expected or {}
    if servo_id in expected.get(baud, ()):
        raise ConfigError(f"id {servo_id} is among the ids already set up at {baud} bit/s")
    found = find_lone_servo(open_at, search_order(baud), expected)
    written: dict[str, int] = {}
    with open_at(found.baud) as bus:
        torque_off_id(bus, found.servo_id)
        if found.servo_id != servo_id:
            write_id(bus, found.servo_id, servo_id)
            written["id"] = servo_id
        if found.baud != baud:
            write_baud(bus, servo_id, baud)
            written["baud_rate"] = baud_code(baud)
    with open_at(baud) as bus:
        model, firmware, took = verify(bus, servo_id, baud, clock, "its new id and baud")
    name = Sighting(servo_id, model, firmware, baud).model
    if model_number is not None and model != model_number:
        wanted = Sighting(servo_id, model_number, 0, baud).model
        raise ConfigError(
            f"servo id {servo_id} is a {name} (model {model}); the rig wants a {wanted}. "
            "Its id and baud are written; plug in the right servo, or fix the rig file"
        )
    return SetupReport(found, servo_id, baud, name, model, firmware, written, took)


def find_id(open_at: OpenAt, servo_id: int, bauds: list[int]) -> int:
    """The first of ``bauds`` at which ``servo_id`` answers a ping.

    Raises:
        BusError: it answers at none of them.
    """
    for baud in bauds:
        with contextlib.suppress(BusError), open_at(baud) as bus:
            if answers_within(bus, servo_id):
                return baud
    raise BusError(
        f"servo id {servo_id} answers at none of {', '.join(map(str, bauds))} bit/s; run "
        "`sim2real hw scan --all-bauds`",
        servo_id=servo_id,
    )


def set_baud(
    open_at: OpenAt, servo_id: int, baud: int, to_baud: int, clock: Callable[[], float]
) -> tuple[int, int, float]:
    """Move ``servo_id`` from ``baud`` to ``to_baud``: torque off, write, verify there.

    Returns:
        (model number, firmware, how long it took to answer at the new baud [s]).
    """
    if to_baud not in openable_bauds():
        raise ConfigError(f"--to {to_baud}: pick one of {openable_bauds()} bit/s")
    with open_at(baud) as bus:
        torque_off_id(bus, servo_id)
        write_baud(bus, servo_id, to_baud)
    with open_at(to_baud) as bus:
        return verify(bus, servo_id, to_baud, clock, "its baud change")


def reboot_id(bus: RawBus, servo_id: int, clock: Callable[[], float]) -> float:
    """REBOOT one servo by id and wait (bounded) until it answers; how long that took [s].

    One REBOOT only (sent again it would reboot the servo mid-boot); an XL430 may reboot
    without a status (DynamixelSDK #283), so a missing status is no failure.
    """
    if not answers_within(bus, servo_id):
        raise BusError(f"servo id {servo_id} does not answer; run `sim2real hw scan`", servo_id)
    start = clock()
    with contextlib.suppress(TransferError):
        bus._raw_reboot(servo_id)
    await_answer(bus, servo_id, clock)
    return clock() - start


def factory_reset(
    open_at: OpenAt,
    servo_id: int,
    baud: int,
    option: int,
    clock: Callable[[], float] = time.monotonic,
) -> tuple[int, int, float]:
    """FACTORY_RESET ``servo_id`` (torque off first), then wait for it where it will be.

    Option 0xFF resets everything (it comes back as ID 1 at 57,600), 0x01 all but the ID
    (back at 57,600), 0x02 all but ID and baud (e-Manual, Protocol 2.0, Factory Reset).

    Returns:
        (its id after, its baud after [bit/s], how long it took to answer [s]).
    """
    with open_at(baud) as bus:
        if not answers_within(bus, servo_id):
            raise BusError(
                f"servo id {servo_id} does not answer at {baud} bit/s; run `sim2real hw scan "
                "--all-bauds`",
                servo_id,
            )
        torque_off_id(bus, servo_id)
        start = clock()
        try:
            error = bus._raw_factory_reset(servo_id, option)
        except TransferError:
            error = 0  # the ping after tells
        if error_code(error):
            raise BusError(
                f"servo id {servo_id}: factory reset refused (status 0x{error:02x}: "
                f"{status_error_text(error)})",
                servo_id,
            )
    new_id = servo_id if option in (RESET_KEEP_ID, RESET_KEEP_ID_AND_BAUD) else FACTORY_ID
    new_baud = baud if option == RESET_KEEP_ID_AND_BAUD else FACTORY_BAUD
    with open_at(new_baud) as bus:
        verify(bus, new_id, new_baud, clock, "its factory reset")
    return new_id, new_baud, clock() - start


def blink(
    bus: ServoBus,
    servo_id: int,
    seconds: float,
    sleep: Callable[[float], None] = time.sleep,
    half_period_s: float = 0.25,
) -> int:
    """Blink the servo's LED (address 65) on and off at 1 / (2 ``half_period_s``) Hz for
    ``seconds``, then leave it off (in ``finally``); how many times it lit."""
    led: Register = X_TABLE["led"]
    if not answers_within(bus, servo_id):
        raise BusError(f"servo id {servo_id} does not answer; run `sim2real hw scan`", servo_id)
    flashes = max(1, round(seconds / (2 * half_period_s)))
    try:
        for _ in range(flashes):
            bus.poke(servo_id, led, 1)
            sleep(half_period_s)
            bus.poke(servo_id, led, 0)
            sleep(half_period_s)
    finally:
        with contextlib.suppress(BusError):
            bus.poke(servo_id, led, 0)
    return flashes
