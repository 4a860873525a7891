"""Riding tasks: features, falls and the distance-before-falling score, on plain arrays."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.config import FitnessConfig
from sim2real.errors import ConfigError
from sim2real.sim.start import quat_multiply
from sim2real.tasks import RootTrajectory
from sim2real.tasks.base import ModelIndex, SimState
from sim2real.tasks.ride import CyclistTask, SnowboarderTask, rotation

INDEX = ModelIndex(root_qpos_adr=0, root_qvel_adr=0, body_ids={"board": 1, "head": 2, "pelvis": 3})
CYCLIST = FitnessConfig("cyclist", fall_up_z=0.77)
BOARD = FitnessConfig("snowboarder", fall_up_z=0.5, fall_body="head", fall_height=1.0)


def _roll_quat(angle: float) -> np.ndarray:
    return np.array([np.cos(angle / 2), np.sin(angle / 2), 0.0, 0.0])


def _state(quat: np.ndarray, qvel: np.ndarray, head=(0.0, 0.0, 1.6), hip=(0.0, 0.0, 0.9)):
    qpos = np.concatenate([[0.0, 0.0, 0.0], quat])[None]
    xpos = np.zeros((1, 4, 3))
    xpos[0, 2], xpos[0, 3] = head, hip
    return SimState(qpos, np.asarray(qvel, dtype=float)[None], xpos)


def test_rotation_columns_are_the_body_axes() -> None:
    yaw = np.array([np.cos(0.25), 0.0, 0.0, np.sin(0.25)])  # 0.5 rad about z
    axes = rotation(yaw)
    assert np.allclose(axes[:, 0], [np.cos(0.5), np.sin(0.5), 0.0])
    assert np.allclose(axes[:, 2], [0.0, 0.0, 1.0])


def test_cyclist_features_lean_rate_and_speed() -> None:
    task = CyclistTask(CYCLIST, ("lean", "lean_rate", "speed"), INDEX)
    obs = task.observe(_state(_roll_quat(0.1), [3.0, 4.0, 0.0, 0.7, 0.0, 0.0]))
    assert obs.shape == (1, 3)
    assert np.allclose(obs[0], [0.1, 0.7, 5.0])


def test_cyclist_falls_past_its_lean_limit() -> None:
    task = CyclistTask(CYCLIST, ("lean",), INDEX)
    upright = _state(_roll_quat(0.6), np.zeros(6))  # cos 0.6 = 0.83 > 0.77
    over = _state(_roll_quat(0.8), np.zeros(6))  # cos 0.8 = 0.70
    assert not task.fallen(upright)[0] and task.fallen(over)[0]


def test_snowboarder_features_across_the_board() -> None:
    task = SnowboarderTask(BOARD, ("head_across", "hip_across", "edge"), INDEX)
    # the board rolled by 0.2 rad: its y axis points (0, cos, sin); the head is 0.1 m across
    state = _state(_roll_quat(0.2), np.zeros(6), head=(0.0, 0.1, 1.6), hip=(0.0, -0.05, 0.9))
    head, hip, edge = task.observe(state)[0]
    assert head == pytest.approx(0.1 * np.cos(0.2) + 1.6 * np.sin(0.2))
    assert hip == pytest.approx(-0.05 * np.cos(0.2) + 0.9 * np.sin(0.2))
    assert edge == pytest.approx(0.2)


def test_snowboarder_features_pitch_heading_and_rates() -> None:
    task = SnowboarderTask(BOARD, ("pitch", "pitch_rate", "heading", "yaw_rate"), INDEX)
    # turned 0.4 rad left of the fall line (+x), then the nose raised by 0.1 rad
    turn = np.array([np.cos(0.2), 0.0, 0.0, np.sin(0.2)])
    nose_up = np.array([np.cos(-0.05), 0.0, np.sin(-0.05), 0.0])  # -0.1 rad about y
    quat = quat_multiply(turn, nose_up)
    pitch, pitch_rate, heading, yaw_rate = task.observe(
        _state(quat, [0.0, 0.0, 0.0, 0.3, -0.7, 1.1])
    )[0]
    assert pitch == pytest.approx(0.1)
    assert heading == pytest.approx(0.4)
    assert (pitch_rate, yaw_rate) == pytest.approx((-0.7, 1.1))


def test_snowboarder_turn_accel_is_speed_times_yaw_rate() -> None:
    task = SnowboarderTask(BOARD, ("turn_accel",), INDEX)
    # 5 m/s on the snow turning right at 0.4 rad/s: 2 m/s^2 toward the right
    (accel,) = task.observe(_state(_roll_quat(0.0), [3.0, -4.0, 0.5, 0.0, 0.0, -0.4]))[0]
    assert accel == pytest.approx(-2.0)


def test_snowboarder_slip_and_sink_are_the_velocity_in_the_boards_frame() -> None:
    task = SnowboarderTask(BOARD, ("slip", "sink", "speed"), INDEX)
    # turned 0.5 rad left of the fall line, rolled 0.3 rad onto its edge, moving straight
    # down the fall line at 4 m/s and 0.6 m/s up: the board's y axis is
    # (-sin 0.5 cos 0.3, cos 0.5 cos 0.3, sin 0.3), its z axis (sin 0.5 sin 0.3,
    # -cos 0.5 sin 0.3, cos 0.3)
    turn = np.array([np.cos(0.25), 0.0, 0.0, np.sin(0.25)])
    quat = quat_multiply(turn, _roll_quat(0.3))
    slip, sink, speed = task.observe(_state(quat, [4.0, 0.0, 0.6, 0.0, 0.0, 0.0]))[0]
    assert slip == pytest.approx(-4.0 * np.sin(0.5) * np.cos(0.3) + 0.6 * np.sin(0.3))
    assert sink == pytest.approx(4.0 * np.sin(0.5) * np.sin(0.3) + 0.6 * np.cos(0.3))
    assert speed == pytest.approx(4.0)  # the speed on the floor plane ignores the rise
    # gliding along the board, nothing slips
    along = [4.0 * np.cos(0.5), 4.0 * np.sin(0.5), 0.0, 0.0, 0.0, 0.0]
    slip0, sink0, _ = task.observe(_state(turn, along))[0]
    assert (slip0, sink0) == pytest.approx((0.0, 0.0), abs=1e-12)


def test_snowboarder_falls_when_the_head_drops_or_the_board_turns_over() -> None:
    task = SnowboarderTask(BOARD, ("speed",), INDEX)
    assert not task.fallen(_state(_roll_quat(0.0), np.zeros(6)))[0]
    assert task.fallen(_state(_roll_quat(0.0), np.zeros(6), head=(0.0, 0.0, 0.9)))[0]
    assert task.fallen(_state(_roll_quat(1.2), np.zeros(6)))[0]


def test_distance_is_the_path_length_and_falls_are_reported() -> None:
    task = CyclistTask(CYCLIST, ("lean",), INDEX)
    path = np.array([[0, 0, 0.35], [3, 4, 0.35], [6, 8, 0.35], [6, 8, 0.35]], dtype=float)
    traj = RootTrajectory(pos=path[None], quat=np.tile([1.0, 0, 0, 0], (1, 4, 1)))
    score = task.score(traj, np.zeros(1, dtype=bool), np.ones(1, dtype=bool))
    assert score.distance[0] == pytest.approx(10.0) and score.fitness[0] == pytest.approx(10.0)
    assert score.fell[0] and score.lateral[0] == pytest.approx(8.0)


def test_unknown_feature_and_missing_body_are_named() -> None:
    with pytest.raises(ConfigError, match=r"unknown feature.*wobble.*valid: lean, lean_rate"):
        CyclistTask(CYCLIST, ("lean", "wobble"), INDEX, "task.toml")
    with pytest.raises(ConfigError, match="needs bodies named head, pelvis"):
        SnowboarderTask(BOARD, ("speed",), ModelIndex(0, 0, {"board": 1}), "task.toml")


def test_snowboarder_joint_angle_and_rate_features() -> None:
    index = ModelIndex(0, 0, INDEX.body_ids, joint_adr={"L_knee": (8, 7), "hip_bend": (7, 6)})
    task = SnowboarderTask(BOARD, ("L_knee", "hip_bend_rate", "L_knee_rate"), index)
    qpos = np.concatenate([[0.0, 0.0, 0.0], _roll_quat(0.0), [0.3, -0.2]])[None]
    qvel = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.5, -2.5]])
    obs = task.observe(SimState(qpos, qvel, np.zeros((1, 4, 3))))
    assert np.allclose(obs[0], [-0.2, 1.5, -2.5])
    with pytest.raises(ConfigError, match=r"unknown feature.*R_knee.*L_knee, L_knee_rate"):
        SnowboarderTask(BOARD, ("R_knee",), index, "task.toml")


def test_fall_penalty_is_taken_from_falls_only() -> None:
    config = FitnessConfig("cyclist", fall_up_z=0.77, fall_penalty=4.0)
    task = CyclistTask(config, ("lean",), INDEX)
    path = np.array([[0, 0, 0.35], [3, 4, 0.35]], dtype=float)
    traj = RootTrajectory(pos=np.stack([path, path]), quat=np.tile([1.0, 0, 0, 0], (2, 2, 1)))
    score = task.score(traj, np.zeros(2, dtype=bool), np.array([True, False]))
    assert score.distance == pytest.approx([5.0, 5.0])
    assert score.fitness == pytest.approx([1.0, 5.0])


def test_snowboarder_sensor_features_read_the_sensordata() -> None:
    index = ModelIndex(0, 0, INDEX.body_ids, sensor_adr={"look_toe": 1, "look_heel": 0})
    task = SnowboarderTask(BOARD, ("look_toe", "look_heel"), index)
    state = _state(_roll_quat(0.0), np.zeros(6))
    with_sensors = SimState(state.qpos, state.qvel, state.xpos, np.array([[0.04, 0.07]]))
    assert np.allclose(task.observe(with_sensors)[0], [0.07, 0.04])
    with pytest.raises(ValueError, match="no sensor readings"):
        task.observe(state)
    with pytest.raises(ConfigError, match=r"unknown feature.*look_front.*look_toe, look_heel"):
        SnowboarderTask(BOARD, ("look_front",), index, "task.toml")
