"""From Dynamixel gain registers to a PD law in SI units, and back.

The X-series position controller (Position Control Mode) outputs PWM:
``PWM = KPP * e + KPD * de/dt`` with KPP = P/128, KPD = D/16 (e-Manual, "Position
PID Gain"), e in pulses, PWM in units of 0.113 % of full duty. Full duty at
stall gives the stall torque, so one PWM unit is ~0.00113 x stall torque. The
D term acts on the error change per 1 ms control period. Hence::

    kp [N·m/rad]   = P/128 * 0.00113 * stall_torque * (4096 / 2 pi)
    kv [N·m·s/rad] = D/16  * 0.00113 * stall_torque * (4096 / 2 pi) * 0.001 s

ROBOTIS does not publish this mapping; Rhoban's BAM identification
(https://github.com/Rhoban/bam) found the XL330's P divisor to behave like 256,
so treat these as first estimates to be identified on the rig. For the XL430-W250
at 11.1 V and the factory gains (P 640, D 4000): kp = 5.16 N·m/rad,
kv = 0.26 N·m·s/rad.
"""

from __future__ import annotations

import math

#: one PWM unit as a fraction of full duty (e-Manual: 0.113 %)
PWM_UNIT = 0.00113
#: the firmware's position loop period [s] (the D term differences over it)
POSITION_LOOP_S = 0.001


def _torque_per_pwm_rad(stall_torque_nm: float, ticks_per_rev: int) -> float:
    return PWM_UNIT * stall_torque_nm * ticks_per_rev / (2.0 * math.pi)


def kp_from_register(p_gain: int, stall_torque_nm: float, ticks_per_rev: int = 4096) -> float:
    """Position P gain register -> kp [N·m/rad]."""
    return p_gain / 128.0 * _torque_per_pwm_rad(stall_torque_nm, ticks_per_rev)


def kv_from_register(d_gain: int, stall_torque_nm: float, ticks_per_rev: int = 4096) -> float:
    """Position D gain register -> kv [N·m·s/rad]."""
    return d_gain / 16.0 * _torque_per_pwm_rad(stall_torque_nm, ticks_per_rev) * POSITION_LOOP_S


def p_register_from_kp(kp: float, stall_torque_nm: float, ticks_per_rev: int = 4096) -> int:
    """kp [N·m/rad] -> the nearest Position P gain register value."""
    return round(kp * 128.0 / _torque_per_pwm_rad(stall_torque_nm, ticks_per_rev))


def d_register_from_kv(kv: float, stall_torque_nm: float, ticks_per_rev: int = 4096) -> int:
    """kv [N·m·s/rad] -> the nearest Position D gain register value."""
    per = _torque_per_pwm_rad(stall_torque_nm, ticks_per_rev) * POSITION_LOOP_S
    return round(kv * 16.0 / per)
