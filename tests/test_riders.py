"""The riding characters (cyclist, snowboarder): network shapes, passive baselines, early ends."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.anneal.engines import LocalEngine
from sim2real.cli import main
from sim2real.controllers.registry import controller_config
from sim2real.sim.character import load_character, make_runner
from sim2real.sim.evaluate import evaluate_policy
from sim2real.sim.start import training_starts


@pytest.mark.parametrize(
    ("name", "n_obs", "hidden", "n_joints"),
    [("cyclist", 3, (4,), 2), ("snowboarder", 13, (4,), 6)],
)
def test_network_shapes_match_the_task(
    name: str, n_obs: int, hidden: tuple[int, ...], n_joints: int
) -> None:
    character = load_character(name)
    controller, config = character.controller, controller_config(character.config.controller)
    assert controller.observation_names == config.observations == character.task.observation_names
    assert len(config.observations) == n_obs and config.hidden == hidden
    sizes = (n_obs, *hidden, n_joints)
    assert controller.shapes == [(sizes[i + 1], sizes[i]) for i in range(len(sizes) - 1)]
    assert controller.space.size == sum(
        sizes[i + 1] * sizes[i] + sizes[i + 1] for i in range(len(sizes) - 1)
    )
    obs = np.zeros((3, n_obs))
    params = np.stack([controller.initial_params(np.random.default_rng(i)) for i in range(3)])
    targets = controller.targets(params, obs, np.zeros(3))
    assert targets.shape == (3, n_joints)
    lo, hi = character.scene.joint_range[:, 0], character.scene.joint_range[:, 1]
    assert np.all((targets >= lo) & (targets <= hi))


def test_the_passive_cyclist_falls_within_10_s() -> None:
    evaluation = evaluate_policy("cyclist", trials=10, seed=1000, seconds=10.0, passive=True)
    assert np.sum(evaluation.time < 10.0) >= 8
    assert np.all(evaluation.fell[evaluation.time < 10.0])


def test_a_fallen_episode_stops_where_it_fell() -> None:
    cyclist = load_character("cyclist")
    runner = make_runner(cyclist, 2)
    rng = np.random.default_rng(3)
    params = np.stack([cyclist.controller.initial_params(rng) for _ in range(2)])
    batch = runner.run(params, 8.0)
    assert np.all(batch.score.fell) and np.all(batch.steps < 400)
    for i, k in enumerate(batch.steps):
        frozen = batch.trajectory.pos[i, k + 1 :]
        assert np.allclose(frozen, frozen[0])  # the root no longer moves
        assert batch.score.distance[i] < 4.0 * (k + 1) * 0.02 + 1.0  # about the home speed


def test_each_candidate_rides_all_training_starts() -> None:
    board = load_character("snowboarder")
    starts = training_starts(board.config.anneal, seed=1)
    per = board.config.anneal.episodes_per_candidate
    assert starts is not None and len(starts.yaw) == per > 1
    rng = np.random.default_rng(0)
    candidates = np.stack([board.controller.initial_params(rng) for _ in range(2)])
    fitness, _ = LocalEngine(board, 2, 1.0, seed=1).evaluate(candidates)
    alone = make_runner(board, per)
    for i, params in enumerate(candidates):
        score = alone.run(np.repeat(params[None], per, axis=0), 1.0, start=starts).score
        assert fitness[i] == pytest.approx(score.fitness.mean())


def test_evaluate_a_character_name_needs_passive(capsys) -> None:
    assert main(["evaluate", "cyclist"]) == 2
    assert "add --passive" in capsys.readouterr().err


def test_the_snowboarders_joint_features_read_its_joints() -> None:
    character = load_character("snowboarder")
    index = character.scene.task_index()
    assert set(index.joint_adr) == {*character.scene.joint_names, "R_hip"}  # the passive hip too
    model = character.scene.model
    knee = model.joint("L_knee")
    assert index.joint_adr["L_knee"] == (int(knee.qposadr[0]), int(knee.dofadr[0]))
