"""Physical specs of a servo model, in SI units, with their sources.

Sources: ROBOTIS e-Manual pages of each model (Specifications table).
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ServoSpec:
    """What a servo can do.

    Attributes:
        stall_torque_nm: stall torque [N·m] at ``rated_voltage_v``.
        no_load_speed_rad_s: no-load speed [rad/s] at ``rated_voltage_v``.
        stall_current_a: stall current [A] at ``rated_voltage_v``.
        rated_voltage_v: the voltage the two figures above are given at [V].
        voltage_range_v: recommended supply range [V].
        gear_ratio: motor turns per output turn.
        mass_kg: [kg].
        ticks_per_rev: encoder resolution (4096 for the X-series).
        position_ticks: (min, max) Goal Position in Position Control Mode.
        velocity_unit_rpm: one count of Present Velocity [rev/min].
        current_unit_a: one count of Present Current [A], None when the model reports
            Present Load (per mille of the maximum torque) instead.
        rotor_inertia_kg_m2: the motor rotor's inertia [kg·m²] (not published: an
            estimate for a coreless motor of the servo's size); seen at the output as
            ``armature = rotor_inertia * gear_ratio**2``.
        friction_nm: static friction of the gearbox at the output [N·m] (not published:
            estimated as ~2 % of the stall torque; identify it with ``sim2real sysid``).
    """

    stall_torque_nm: float
    no_load_speed_rad_s: float
    stall_current_a: float
    rated_voltage_v: float
    voltage_range_v: tuple[float, float]
    gear_ratio: float
    mass_kg: float
    ticks_per_rev: int = 4096
    position_ticks: tuple[int, int] = (0, 4095)
    velocity_unit_rpm: float = 0.229
    current_unit_a: float | None = None
    rotor_inertia_kg_m2: float = 8e-8
    friction_nm: float = 0.03

    @property
    def rad_per_tick(self) -> float:
        return 2.0 * math.pi / self.ticks_per_rev

    @property
    def velocity_unit_rad_s(self) -> float:
        """One count of Present Velocity [rad/s]."""
        return self.velocity_unit_rpm * 2.0 * math.pi / 60.0

    @property
    def armature_kg_m2(self) -> float:
        """Rotor inertia reflected through the gearbox [kg·m²]."""
        return self.rotor_inertia_kg_m2 * self.gear_ratio**2

    def stall_torque_at(self, voltage_v: float) -> float:
        """Stall torque [N·m] at ``voltage_v``, scaled linearly from the rated voltage."""
        return self.stall_torque_nm * voltage_v / self.rated_voltage_v

    def no_load_speed_at(self, voltage_v: float) -> float:
        """No-load speed [rad/s] at ``voltage_v``, scaled linearly from the rated voltage."""
        return self.no_load_speed_rad_s * voltage_v / self.rated_voltage_v


def rpm(value: float) -> float:
    """rev/min -> rad/s."""
    return value * 2.0 * math.pi / 60.0
