"""A model's sensors as task features, end to end: a rangefinder added to a copy of the
snowboarder is indexed by the scene and read by both simulation loops."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from sim2real.characters import character_dir
from sim2real.envs.episodes import BatchEpisodes
from sim2real.sim.character import load_character, make_runner

#: a rangefinder 5 cm above the board's running surface, ahead of its nose, looking down
SITE = '<site name="look" pos="0.85 0 0.05" zaxis="0 0 -1" size="0.01"/>\n      '
SENSOR = '<sensor><rangefinder name="look" site="look"/></sensor>\n  <keyframe>'


@pytest.fixture()
def looking_board(tmp_path: Path) -> Path:
    """A copy of models/snowboarder whose network also reads the rangefinder ``look``."""
    folder = tmp_path / "snowboarder"
    shutil.copytree(character_dir("snowboarder"), folder)
    model = folder / "snowboarder.xml"
    xml = model.read_text()
    xml = xml.replace("<!-- left (rear) leg", SITE + "<!-- left (rear) leg", 1)
    model.write_text(xml.replace("<keyframe>", SENSOR, 1))
    task = folder / "task.toml"
    text = task.read_text().replace('"hip_bend_rate"]', '"hip_bend_rate", "look"]', 1)
    task.write_text(text.replace("5.0, 5.0, 5.0]", "5.0, 5.0, 5.0, 0.05]", 1))
    return folder


class _Recording:
    """Drives the character's own network and keeps every observation it is handed."""

    def __init__(self, inner) -> None:
        self.inner, self.seen = inner, []

    def __getattr__(self, name: str):
        return getattr(self.inner, name)

    def targets(self, params, obs, t):
        self.seen.append(obs.copy())
        return self.inner.targets(params, obs, t)


def test_a_rangefinder_is_indexed_and_observed_by_both_loops(looking_board: Path) -> None:
    board = load_character(looking_board)
    assert board.scene.task_index().sensor_adr["look"] == 0  # then scene.xml's torques
    assert board.task.observation_names[-1] == "look"
    # standing on flat snow at home the ray meets the snow about 5 cm below the site
    episodes = BatchEpisodes(board, 1, threads=1, observations=("look", "speed"))
    first = episodes.reset(np.array([0]))
    assert first[0, 0] == pytest.approx(0.05, abs=0.003)
    recording = _Recording(board.controller)
    runner = make_runner(board, 1, 1, controller=recording)
    params = board.controller.initial_params(np.random.default_rng(0))[None]
    runner.run(params, 0.4)
    look = np.array([obs[0, -1] for obs in recording.seen])
    assert look[0] == pytest.approx(0.05, abs=0.003)
    assert np.all((look > 0.0) & (look < 0.3))  # the snow stays in sight on a short ride
    # a control step later the environment hands over that step's reading
    step = episodes.step(np.zeros((1, board.scene.model.nu)))
    assert step.observation[0, 0] == pytest.approx(0.05, abs=0.01)


FORCES = ("hip_bend_force", "hip_twist_force", "L_knee_force", "R_knee_force")
FORCES += ("L_ankle_force", "R_ankle_force")


def test_the_snowboarders_torque_sensors_read_each_servos_torque_in_both_loops() -> None:
    """scene.xml's <actuatorfrc> sensors: each servo's torque [N m], as stepped by one
    MjData and by the batched episodes PPO trains on, the same numbers."""
    import mujoco

    board = load_character("snowboarder")
    assert set(FORCES) <= set(board.scene.task_index().sensor_adr)
    episodes = BatchEpisodes(board, 1, threads=1, observations=FORCES)
    episodes.reset(np.array([0]))
    actions = np.array([[0.5, -0.3, 0.8, -0.8, 0.4, -0.2]])  # of each servo's half range
    batched = episodes.step(actions).observation[0]
    model = board.scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, board.scene.home_key_id)
    data.ctrl[:] = episodes.targets(actions)[0]
    mujoco.mj_step(model, data, episodes.n_substeps)
    np.testing.assert_allclose(batched, data.actuator_force, rtol=1e-9, atol=1e-9)
    assert np.all(np.abs(batched) > 1.0)  # every servo pushes toward its new target
    assert np.all(np.abs(batched) <= [300, 300, 400, 400, 400, 400])  # within forcerange
