"""A Dynamixel control table as data: one frozen ``Register`` per item.

Source: ROBOTIS e-Manual, X-series control tables
(https://emanual.robotis.com/docs/en/dxl/x/xl430-w250/#control-table,
.../xm430-w350/#control-table, .../xl330-m288/#control-table).
"""

from __future__ import annotations

import enum
from collections.abc import Iterator, Mapping
from dataclasses import dataclass


class Access(enum.Enum):
    """R: read-only. RW: read and write."""

    R = "R"
    RW = "RW"


class Area(enum.Enum):
    """EEPROM items keep their value through power cycles and are writable only with
    Torque Enable = 0; RAM items reset at power-on."""

    EEPROM = "EEPROM"
    RAM = "RAM"


@dataclass(frozen=True)
class Register:
    """One control-table item.

    Attributes:
        name: snake_case name, e.g. ``goal_position``.
        address: byte address.
        size: bytes (1, 2 or 4), little-endian on the wire.
        access: R or RW.
        area: EEPROM or RAM.
        unit: what one count means, e.g. ``"0.229 rpm"`` or ``"pulse"``.
        low, high: valid range of the raw value (signed where ``signed``).
        default: factory value (None where the e-Manual gives none).
        signed: whether the raw value is two's complement.
    """

    name: str
    address: int
    size: int
    access: Access
    area: Area
    unit: str
    low: int
    high: int
    default: int | None = None
    signed: bool = False

    def in_range(self, value: int) -> bool:
        return self.low <= value <= self.high

    def encode(self, value: int) -> bytes:
        """Raw value -> little-endian bytes (two's complement when signed)."""
        return int(value).to_bytes(self.size, "little", signed=self.signed and value < 0)

    def decode(self, data: bytes) -> int:
        """Little-endian bytes -> raw value."""
        return int.from_bytes(bytes(data[: self.size]), "little", signed=self.signed)


@dataclass(frozen=True)
class ControlTable:
    """The registers of one servo model, by name."""

    registers: Mapping[str, Register]

    def __getitem__(self, name: str) -> Register:
        try:
            return self.registers[name]
        except KeyError:
            raise KeyError(
                f"no register {name!r}; this table has: {', '.join(self.registers)}"
            ) from None

    def __contains__(self, name: object) -> bool:
        return name in self.registers

    def __iter__(self) -> Iterator[Register]:
        return iter(sorted(self.registers.values(), key=lambda r: r.address))

    def at(self, address: int) -> Register | None:
        """The register that starts at ``address``, if any."""
        for register in self.registers.values():
            if register.address == address:
                return register
        return None

    def covering(self, address: int, length: int) -> list[Register]:
        """Registers overlapping bytes [address, address + length)."""
        return [r for r in self if r.address < address + length and address < r.address + r.size]

    @property
    def size(self) -> int:
        """Bytes from address 0 to the end of the last register."""
        return max(r.address + r.size for r in self.registers.values())
