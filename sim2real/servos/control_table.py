"""A Dynamixel control table as data: one frozen ``Register`` per item.

Source: ROBOTIS e-Manual, X-series control tables
(https://emanual.robotis.com/docs/en/dxl/x/xl430-w250/#control-table,
.../xm430-w350/#control-table, .../xl330-m288/#control-table).
"""

from __future__ import annotations

import enum
import functools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from fractions import Fraction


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
        scale: what one count is worth in ``si_unit`` (exact: ``Fraction(1, 10)`` for
            0.1 V), None for items without a physical unit (ids, codes, bit fields).
        si_unit: the unit ``to_si`` returns, e.g. ``"V"``, ``"rad/s"``, ``"s"``.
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
    scale: Fraction | None = None
    si_unit: str = ""

    def in_range(self, value: int) -> bool:
        return self.low <= value <= self.high

    def encode(self, value: int) -> bytes:
        """Raw value -> little-endian bytes (two's complement when signed)."""
        return int(value).to_bytes(self.size, "little", signed=self.signed and value < 0)

    def decode(self, data: bytes) -> int:
        """Little-endian bytes -> raw value."""
        return int.from_bytes(bytes(data[: self.size]), "little", signed=self.signed)

    def to_si(self, raw: int) -> float:
        """Raw value -> ``si_unit`` (correctly rounded: 111 counts of 0.1 V are 11.1 V)."""
        scale = self._scale()
        return int(raw) * scale.numerator / scale.denominator

    def from_si(self, value: float | Fraction) -> int:
        """A value in ``si_unit`` -> the nearest raw value (not range-checked)."""
        return round(Fraction(value) / self._scale())

    def _scale(self) -> Fraction:
        if self.scale is None:
            raise ValueError(f"{self.name} has no physical unit (its unit: {self.unit!r})")
        return self.scale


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
        return iter(self._by_address)

    @functools.cached_property
    def _by_address(self) -> tuple[Register, ...]:
        return tuple(sorted(self.registers.values(), key=lambda r: r.address))

    @functools.cached_property
    def _starts(self) -> dict[int, Register]:
        return {r.address: r for r in self.registers.values()}

    @functools.cached_property
    def _owners(self) -> tuple[Register | None, ...]:
        """The register each byte address belongs to (None for a gap)."""
        owners: list[Register | None] = [None] * self.size
        for register in self._by_address:
            for k in range(register.size):
                owners[register.address + k] = register
        return tuple(owners)

    def at(self, address: int) -> Register | None:
        """The register that starts at ``address``, if any."""
        return self._starts.get(address)

    def covering(self, address: int, length: int) -> list[Register]:
        """Registers overlapping bytes [address, address + length), in address order."""
        out: list[Register] = []
        owners = self._owners
        for a in range(max(0, address), min(address + length, len(owners))):
            register = owners[a]
            if register is not None and (not out or out[-1] is not register):
                out.append(register)
        return out

    @functools.cached_property
    def size(self) -> int:
        """Bytes from address 0 to the end of the last register."""
        return max(r.address + r.size for r in self.registers.values())
