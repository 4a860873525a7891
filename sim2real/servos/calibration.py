"""Ticks <-> radians, in one place: direction, zero offset and wrap.

A joint's calibration says which encoder reading is joint angle 0 and whether
the servo turns the joint's way (+1) or the other (-1, a mirror-mounted servo).
Readings are wrapped to the half-turn around the zero, so a zero near the end of
the encoder's range still gives continuous angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def wrap_ticks(delta: int, ticks_per_rev: int = 4096) -> int:
    """Wrap a tick difference into [-ticks_per_rev/2, ticks_per_rev/2)."""
    half = ticks_per_rev // 2
    return (delta + half) % ticks_per_rev - half


@dataclass(frozen=True)
class JointCalibration:
    """Calibration of one joint's servo.

    Attributes:
        direction: +1 when a positive joint angle is the servo's positive (CCW)
            direction, -1 when the servo is mounted the other way round.
        zero_ticks: the Present Position reading at joint angle 0 [pulse].
        ticks_per_rev: encoder pulses per turn (4096 for the X-series).
        velocity_unit_rad_s: one count of Present Velocity [rad/s] (0.229 rpm).
    """

    direction: int = 1
    zero_ticks: int = 2048
    ticks_per_rev: int = 4096
    velocity_unit_rad_s: float = 0.229 * 2.0 * math.pi / 60.0

    def __post_init__(self) -> None:
        if self.direction not in (1, -1):
            raise ValueError(f"direction must be 1 or -1, got {self.direction}")

    @property
    def rad_per_tick(self) -> float:
        return 2.0 * math.pi / self.ticks_per_rev

    def ticks_to_rad(self, ticks: int) -> float:
        """Present Position [pulse] -> joint angle [rad]."""
        return (
            self.direction
            * wrap_ticks(int(ticks) - self.zero_ticks, self.ticks_per_rev)
            * (self.rad_per_tick)
        )

    def rad_to_ticks(self, angle: float) -> int:
        """Joint angle [rad] -> Goal Position [pulse] (nearest tick, not wrapped)."""
        return self.zero_ticks + self.direction * round(angle / self.rad_per_tick)

    def velocity_to_rad_s(self, counts: int) -> float:
        """Present Velocity [0.229 rpm] -> joint velocity [rad/s]."""
        return self.direction * int(counts) * self.velocity_unit_rad_s

    def effort_sign(self, value: float) -> float:
        """A servo-frame signed quantity (load, current) in the joint's frame."""
        return self.direction * value
