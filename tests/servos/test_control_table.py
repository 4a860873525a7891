"""Registers as typed handles with their SI scale: raw counts <-> SI, exactly."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest

from sim2real.servos.calibration import JointCalibration
from sim2real.servos.models import SERVO_MODELS, XL430_W250, XM430_W350

TABLE = XL430_W250.table


def test_decimal_units_convert_exactly() -> None:
    voltage = TABLE["present_input_voltage"]
    assert voltage.si_unit == "V" and voltage.scale == Fraction(1, 10)
    assert voltage.to_si(111) == 11.1  # not 11.100000000000001
    assert voltage.from_si(11.1) == 111
    assert TABLE["present_temperature"].to_si(41) == 41.0
    assert TABLE["present_load"].to_si(-250) == -0.25
    assert TABLE["realtime_tick"].to_si(1500) == 1.5


def test_time_units_give_the_register_values_configure_writes() -> None:
    watchdog = TABLE["bus_watchdog"]
    assert watchdog.from_si(0.1) == 5 and watchdog.to_si(5) == pytest.approx(0.1)
    assert all(watchdog.from_si(Fraction(ms, 1000)) == ms // 20 for ms in range(0, 2541, 20))
    delay = TABLE["return_delay_time"]
    assert all(delay.from_si(Fraction(us, 10**6)) == us // 2 for us in range(0, 509, 2))


def test_angles_and_speeds_match_the_calibration() -> None:
    cal = JointCalibration()
    position, velocity = TABLE["present_position"], TABLE["present_velocity"]
    assert position.si_unit == "rad" and velocity.si_unit == "rad/s"
    for counts in (-4096, -7, 0, 1, 1024, 123456):
        assert position.to_si(counts) == counts * cal.rad_per_tick
        assert velocity.to_si(counts) == counts * cal.velocity_unit_rad_s
    assert position.to_si(1024) == pytest.approx(math.pi / 2)


def test_current_is_in_the_models_unit() -> None:
    current = XM430_W350.table["present_current"]
    assert current.si_unit == "A"
    assert current.to_si(1000) == 1000 * XM430_W350.spec.current_unit_a
    assert "present_current" not in TABLE


def test_round_trips_on_every_scaled_register() -> None:
    for model in SERVO_MODELS.values():
        for register in model.table:
            if register.scale is None:
                continue
            for raw in {register.low, register.high, (register.low + register.high) // 2}:
                assert register.from_si(register.to_si(raw)) == raw, register.name


def test_items_without_a_unit_refuse_conversion() -> None:
    with pytest.raises(ValueError, match="hardware_error_status has no physical unit"):
        TABLE["hardware_error_status"].to_si(1)
    with pytest.raises(ValueError, match="torque_enable"):
        TABLE["torque_enable"].from_si(1.0)
