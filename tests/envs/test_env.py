"""The single environment: Gymnasium's checker, registration, returns equal to evaluate's
fitness, servo parameters, randomized copies and rendering."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim2real.envs as envs
from sim2real.characters import character_dir
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import policy_params
from sim2real.sim.evaluate import evaluate_policy
from sim2real.sim.servo import ServoDeviation


@pytest.mark.parametrize("model", ["spider", "cyclist", "snowboarder", "hexapod"])
def test_gymnasium_checker_passes(model: str) -> None:
    """Every bundled character (hexapod: imported from X3D, models/hexapod/README.md)."""
    env = envs.make(model)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # unbounded features
        check_env(env, skip_render_check=True)
    n = len(env.joint_names)
    assert env.action_space.shape == (n,)
    assert env.observation_names[-n:] == tuple(f"qvel:{j}" for j in env.joint_names)
    assert env.observation_space.shape == (len(env.observation_names),)


def test_registered_ids_make_the_bundled_characters() -> None:
    env = gym.make("sim2real/Cyclist-v0")
    assert env.unwrapped.character.name == "cyclist"
    assert env.unwrapped.observation_names[:3] == ("lean", "lean_rate", "speed")
    obs, _ = env.reset(seed=3)
    assert obs.shape == env.observation_space.shape
    env.close()


def _episode(env: envs.Sim2RealEnv, name: str, trial: int) -> tuple[float, float, int]:
    """Run the shipped policy of ``name`` through the env from evaluate's trial ``trial``
    (seed 1000): its return, its last fitness and its steps."""
    character = env.character
    path = character_dir(name) / "policy.json"
    params = policy_params(character, load_policy(path), path)[None]
    controller = character.controller
    n_task_obs = len(character.task.observation_names)
    obs, _ = env.reset(options={"trial": (1000, trial)})
    total, k = 0.0, 0
    while True:
        if controller.open_loop:  # the FDC: targets of time, normalized to the ranges
            t = np.array([k * character.config.control_dt])
            targets = controller.targets(params, np.zeros((1, 0)), t)[0]
            action = (targets - env.episodes.center) / env.episodes.half_range
        else:  # the MLP: its tanh output is the normalized action
            h = obs[None, :n_task_obs] / controller.observation_scale
            for weight, bias in controller.layers(params):
                h = np.tanh(np.einsum("boi,bi->bo", weight, h) + bias)
            action = h[0]
        obs, reward, terminated, truncated, info = env.step(action)
        total, k = total + reward, k + 1
        if terminated or truncated:
            return total, info["fitness"], k


@pytest.mark.parametrize(("name", "seconds"), [("spider", 4.0), ("cyclist", 6.0)])
def test_the_return_is_evaluates_fitness(name: str, seconds: float) -> None:
    """The FDC spider (open loop in evaluate) and the MLP cyclist (closed loop, falls end
    it), both trials from the same starts as ``sim2real evaluate --seed 1000``."""
    evaluation = evaluate_policy(
        character_dir(name) / "policy.json", trials=2, seed=1000, seconds=seconds, threads=1
    )
    env = envs.make(name, seconds=seconds)
    for trial in range(2):
        total, fitness, steps = _episode(env, name, trial)
        assert total == pytest.approx(evaluation.fitness[trial], abs=1e-9)
        assert fitness == pytest.approx(evaluation.fitness[trial], abs=1e-12)
        assert steps * env.control_dt == pytest.approx(evaluation.time[trial])


def test_servo_params_and_randomized_copies_reach_the_simulation(tmp_path) -> None:
    params = tmp_path / "servo_fit.toml"
    params.write_text(ServoDeviation(kp_scale=0.7).to_toml())
    nominal = envs.make("spider")
    softer = envs.make("spider", servo_params=params)
    act = nominal.character.scene.model.actuator_gainprm[:, 0]
    soft = softer.character.scene.model.actuator_gainprm[:, 0]
    assert soft == pytest.approx(0.7 * act)
    randomized = envs.make("spider", randomize=True)
    copies = randomized.variants.copies
    seen = {randomized.reset(seed=s)[1]["copy"] for s in range(12)}
    assert len(seen) > 1 and seen <= set(range(copies))
    gains = randomized.episodes.batch.expand("actuator_gainprm")[0, :, 0]
    k = randomized.episodes.copy[0]
    assert gains == pytest.approx(act * randomized.variants.kp[k])


def test_rgb_array_frames() -> None:
    env = envs.make("spider", render_mode="rgb_array")
    env.reset(seed=0)
    env.step(np.zeros(env.action_space.shape))
    try:
        frame = env.render()
    except Exception as exc:  # no OpenGL on this machine
        pytest.skip(f"offscreen rendering unavailable: {exc}")
    finally:
        env.close()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.std() > 0  # not a blank image


def test_a_fallen_episodes_return_is_evaluates_fitness() -> None:
    """The passive cyclist (every joint held at home) falls: the return stops where
    evaluate's episode stopped."""
    evaluation = evaluate_policy("cyclist", trials=2, seed=1000, seconds=8.0, passive=True)
    env = envs.make("cyclist", seconds=8.0)
    scene = env.character.scene
    hold = (scene.home_qpos[scene.joint_qpos_adr] - env.episodes.center) / env.episodes.half_range
    for trial in range(2):
        env.reset(options={"trial": (1000, trial)})
        total, steps, terminated, truncated = 0.0, 0, False, False
        while not (terminated or truncated):
            _, reward, terminated, truncated, _ = env.step(hold)
            total, steps = total + reward, steps + 1
        assert evaluation.fell[trial] and terminated
        assert total == pytest.approx(evaluation.fitness[trial], abs=1e-9)
        assert steps * env.control_dt == pytest.approx(evaluation.time[trial])


def test_a_freshly_imported_x3d_character_passes_the_checker(tmp_path) -> None:
    """The hexapod's X3D through `sim2real import-x3d` into a new folder, then the checker."""
    from sim2real.cli import main

    folder = tmp_path / "robot"
    x3d = character_dir("hexapod") / "hexapod.x3d"
    assert main(["import-x3d", str(x3d), "-o", str(folder)]) == 0
    env = envs.make(folder)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")
        check_env(env, skip_render_check=True)
    with pytest.raises(ValueError, match="non-finite action"):
        env.reset(seed=1)
        env.step(np.full(env.action_space.shape, np.nan))
