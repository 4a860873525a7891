"""Perturbed starts: heading, lean, speed and shift of the root; training starts from the seed."""

from __future__ import annotations

import numpy as np

from sim2real.config import AnnealConfig
from sim2real.sim.start import StartOffsets, apply_start, training_starts
from sim2real.tasks.ride import rotation


def _home() -> tuple[np.ndarray, np.ndarray]:
    qpos = np.array([[0.0, 0.0, 0.35, 1.0, 0.0, 0.0, 0.0, 0.2]])
    qvel = np.array([[4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 11.4]])  # rolling at 4 m/s, a wheel at 11.4
    return qpos, qvel


def test_turn_lean_and_speed() -> None:
    qpos, qvel = _home()
    offsets = StartOffsets(np.array([0.3]), np.array([0.05]), np.array([6.0]), np.array([2.0]))
    apply_start(qpos, qvel, 0, 0, offsets)
    axes = rotation(qpos[0, 3:7])
    assert np.allclose(axes[:2, 0] / np.hypot(*axes[:2, 0]), [np.cos(0.3), np.sin(0.3)])
    assert np.isclose(np.arcsin(axes[2, 1]), 0.05)  # leaned about its own forward axis
    assert np.allclose(qvel[0, :2], 6.0 * np.array([np.cos(0.3), np.sin(0.3)]))
    assert np.isclose(qvel[0, 6], 11.4 * 1.5)  # the wheel keeps rolling without slip
    assert qpos[0, 1] == 2.0 and qpos[0, 7] == 0.2


def test_nan_speed_keeps_the_home_speed() -> None:
    qpos, qvel = _home()
    apply_start(qpos, qvel, 0, 0, StartOffsets(np.zeros(1), np.zeros(1), np.full(1, np.nan)))
    assert np.allclose(qvel, _home()[1]) and np.allclose(qpos, _home()[0])


def test_training_starts_come_from_the_seed_and_begin_at_home() -> None:
    config = AnnealConfig(
        1.0,
        0.001,
        0.99,
        4,
        1.0,
        {},
        episodes_per_candidate=4,
        start_heading_rad=0.2,
        start_lateral_m=3.0,
        start_speed=(2.0, 4.0),
    )
    a, b, c = training_starts(config, 1), training_starts(config, 1), training_starts(config, 2)
    assert a is not None and b is not None and c is not None
    assert np.array_equal(a.yaw, b.yaw) and not np.array_equal(a.yaw, c.yaw)
    assert a.yaw[0] == 0.0 and a.shift_y[0] == 0.0 and np.isnan(a.speed[0])
    assert np.all(np.abs(a.yaw) <= 0.2) and np.all(np.abs(a.shift_y) <= 3.0)
    assert np.all((a.speed[1:] >= 2.0) & (a.speed[1:] <= 4.0))
    single = AnnealConfig(1.0, 0.001, 0.99, 4, 1.0, {})
    assert training_starts(single, 1) is None
