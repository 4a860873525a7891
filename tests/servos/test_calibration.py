"""Ticks <-> radians: direction, zero offset, wrap, velocity."""

from __future__ import annotations

import math

import pytest

from sim2real.servos.calibration import JointCalibration, wrap_ticks

TICK = 2 * math.pi / 4096


def test_zero_offset_and_scale() -> None:
    cal = JointCalibration(direction=1, zero_ticks=2048)
    assert cal.ticks_to_rad(2048) == 0.0
    assert cal.ticks_to_rad(2048 + 1024) == pytest.approx(math.pi / 2)
    assert cal.rad_to_ticks(math.pi / 2) == 3072
    assert cal.rad_to_ticks(-0.5) == 2048 - round(0.5 / TICK)


def test_direction_mirrors() -> None:
    forward = JointCalibration(direction=1, zero_ticks=1000)
    mirrored = JointCalibration(direction=-1, zero_ticks=1000)
    assert mirrored.ticks_to_rad(1100) == pytest.approx(-forward.ticks_to_rad(1100))
    assert mirrored.rad_to_ticks(0.3) == 2000 - forward.rad_to_ticks(0.3)
    assert mirrored.velocity_to_rad_s(10) == pytest.approx(-forward.velocity_to_rad_s(10))


@pytest.mark.parametrize("direction", [1, -1])
@pytest.mark.parametrize("zero", [0, 5, 2048, 4090])
def test_round_trip_within_half_a_tick(direction: int, zero: int) -> None:
    cal = JointCalibration(direction=direction, zero_ticks=zero)
    for angle in (-1.2, -0.3, 0.0, 0.00077, 0.5, 1.9):
        ticks = cal.rad_to_ticks(angle)
        assert abs(cal.ticks_to_rad(ticks % 4096) - angle) <= TICK / 2 + 1e-12


def test_wrap_keeps_angles_continuous_across_the_encoder_end() -> None:
    cal = JointCalibration(direction=1, zero_ticks=4090)
    # 4095 -> 0 is one step on the encoder, not a jump of a whole turn
    assert cal.ticks_to_rad(4095) == pytest.approx(5 * TICK)
    assert cal.ticks_to_rad(3) == pytest.approx(9 * TICK)
    assert wrap_ticks(2048) == -2048 and wrap_ticks(2047) == 2047 and wrap_ticks(-4000) == 96


def test_velocity_unit() -> None:
    cal = JointCalibration()
    # one count is 0.229 rev/min
    assert cal.velocity_to_rad_s(100) == pytest.approx(100 * 0.229 * 2 * math.pi / 60)


def test_bad_direction_is_refused() -> None:
    with pytest.raises(ValueError):
        JointCalibration(direction=0)
