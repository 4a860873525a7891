"""The vector env: shapes, next-step autoreset, and the same episodes as the single env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import sim2real.envs as envs


def test_make_vec_shapes_and_next_step_autoreset() -> None:
    vec = gym.make_vec(
        "sim2real/Spider-v0",
        num_envs=3,
        vectorization_mode="vector_entry_point",
        seconds=0.1,
        threads=1,
    )
    assert isinstance(vec.unwrapped, envs.Sim2RealVectorEnv)
    assert vec.observation_space.shape == (3, 32) and vec.action_space.shape == (3, 16)
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (3, 32)
    zero = np.zeros((3, 16))
    for step in range(5):  # 0.1 s at 50 Hz: truncated at the fifth step
        obs, reward, terminated, truncated, info = vec.step(zero)
        assert reward.shape == terminated.shape == truncated.shape == (3,)
        for key in ("fitness", "diverged"):  # Gymnasium's vector info: values and masks
            assert info[key].shape == (3,) and info[f"_{key}"].tolist() == [True] * 3
        assert not terminated.any() and truncated.all() == (step == 4)
    obs, reward, terminated, truncated, _ = vec.step(zero)  # the autoreset step
    assert np.all(reward == 0.0) and not terminated.any() and not truncated.any()
    assert np.all(vec.unwrapped.episodes.k == 0)
    home = vec.unwrapped.character.scene.home_qpos[vec.unwrapped.character.scene.joint_qpos_adr]
    noise = vec.unwrapped.character.config.init_noise_rad
    assert np.all(np.abs(obs[:, :16] - home) <= noise + 1e-12)  # a fresh start
    vec.step(zero)
    assert np.all(vec.unwrapped.episodes.k == 1)


def test_the_vector_env_runs_the_single_envs_episodes() -> None:
    """Sub-environment i from evaluate's trial i is step for step the single env's."""
    vec = envs.make_vec("cyclist", num_envs=2, seconds=1.0, threads=2)
    single = envs.make("cyclist", seconds=1.0)
    rng = np.random.default_rng(5)
    actions = rng.uniform(-1, 1, (50, 2, 2))
    obs, _ = vec.reset(options={"trial": (1000, [0, 1])})
    vec_rewards = [vec.step(a)[1] for a in actions]
    for i in range(2):
        first, _ = single.reset(options={"trial": (1000, i)})
        assert first == pytest.approx(obs[i], abs=0)
        rewards = []
        for a in actions:
            _, reward, terminated, truncated, _ = single.step(a[i])
            rewards.append(reward)
            if terminated or truncated:
                break
        assert np.array(rewards) == pytest.approx(
            [r[i] for r in vec_rewards[: len(rewards)]], abs=1e-12
        )


def test_a_fall_terminates_and_the_return_stops_growing() -> None:
    """The cyclist with its handlebar pushed hard to one side falls over."""
    vec = envs.make_vec("cyclist", num_envs=2, seconds=8.0, threads=1)
    vec.reset(seed=1)
    push = np.tile([1.0, -1.0], (2, 1))
    for _ in range(400):
        _, _, terminated, truncated, info = vec.step(push)
        if terminated.any():
            break
    assert terminated.any() and not truncated.any()
    assert not info["diverged"].any()
