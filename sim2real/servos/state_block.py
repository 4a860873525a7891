"""The blocks the host reads every cycle: where they sit in the control table, how they split.

One sync read per control cycle brings every servo's state: the contiguous block
Present Load/Current (126, 2 bytes), Present Velocity (128, 4), Present Position
(132, 4). After ``configure`` has mapped them into Indirect Data 1..12, the same read
also brings Hardware Error Status (70) before the block and Bus Watchdog (98) after
it, so that one read per cycle tells each servo's errors and whether its watchdog
stopped it. Health (Present Input Voltage 144, 2 bytes; Present Temperature 146, 1)
is read at a lower rate. Addresses are the X-series control table's
(``sim2real.servos.models``; its tests check they agree). Everything here is raw
(bytes, counts); ``sim2real.hal`` turns it into SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

#: (address, size) of Present Load/Current .. Present Position
STATE_BLOCK = (126, 10)
#: (address, size) of Present Input Voltage and Present Temperature
HEALTH_BLOCK = (144, 3)
HARDWARE_ERROR_ADDRESS = 70
#: Bus Watchdog (98, 1 byte): reads -1 (0xFF) once it has expired and stopped the servo
BUS_WATCHDOG_ADDRESS = 98
WATCHDOG_EXPIRED = 0xFF
#: the byte addresses ``configure`` maps into Indirect Data 1..12, in order
INDIRECT_STATE = (
    HARDWARE_ERROR_ADDRESS,
    *range(STATE_BLOCK[0], STATE_BLOCK[0] + STATE_BLOCK[1]),
    BUS_WATCHDOG_ADDRESS,
)


@dataclass(frozen=True)
class RawState:
    """One servo's state block as counts.

    Attributes:
        effort: Present Load [0.1 %] or Present Current [the model's current unit].
        velocity: Present Velocity [0.229 rpm].
        position: Present Position [pulse].
    """

    effort: int
    velocity: int
    position: int


@dataclass(frozen=True)
class RawIndirectState:
    """One servo's Indirect Data 1..12: its errors, state block and watchdog."""

    hardware_error: int
    state: RawState
    watchdog_expired: bool


def decode_state(data: bytes) -> RawState:
    """The STATE_BLOCK bytes of one servo -> counts (all signed, little-endian)."""
    return RawState(
        effort=int.from_bytes(data[0:2], "little", signed=True),
        velocity=int.from_bytes(data[2:6], "little", signed=True),
        position=int.from_bytes(data[6:10], "little", signed=True),
    )


def decode_indirect_state(data: bytes) -> RawIndirectState:
    """The INDIRECT_STATE bytes of one servo -> errors, state block, watchdog expired."""
    return RawIndirectState(
        hardware_error=data[0],
        state=decode_state(data[1:]),
        watchdog_expired=data[-1] == WATCHDOG_EXPIRED,
    )
