"""``Sim2RealVectorEnv``: ``num_envs`` copies of a character in one ``mujoco.batch``.

The same environment as ``Sim2RealEnv`` (envs/env.py: actions, observations, reward,
termination), stepped together on mujoco.batch's thread pool as the annealer's
``EpisodeRunner`` steps its candidates: one ``Batch.step`` call per control step for
all sub-environments. Results do not depend on ``threads``.

Autoreset: ``AutoresetMode.NEXT_STEP`` (Gymnasium's default): the step after a
sub-environment's episode ended resets it and returns its first observation, with
reward 0 and neither terminated nor truncated. Each reset draws its start (and its
``[randomize]`` copy) from the vector env's ``np_random``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from sim2real.envs.episodes import BatchEpisodes
from sim2real.envs.setup import ServoParams, build_character, start_episodes


class Sim2RealVectorEnv(VectorEnv):
    """``num_envs`` episodes of one character at once (arguments: ``Sim2RealEnv``'s, and
    ``threads``: mujoco.batch worker threads, 0 all CPUs)."""

    metadata: ClassVar[dict[str, Any]] = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 16,
        model: str | Path = "spider",
        terrain: str = "flat",
        terrain_seed: int = 0,
        servo_params: ServoParams = None,
        randomize: bool = False,
        randomize_seed: int = 0,
        observations: tuple[str, ...] | None = None,
        seconds: float | None = None,
        threads: int = 0,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None:
            raise ValueError("the vector env does not render; render a Sim2RealEnv")
        character, variants = build_character(
            model, terrain, terrain_seed, servo_params, randomize, randomize_seed
        )
        self.character, self.variants = character, variants
        self.num_envs = num_envs
        self.episodes = BatchEpisodes(character, num_envs, threads, observations, seconds, variants)
        self.joint_names = character.scene.joint_names
        self.observation_names = self.episodes.observations.names
        self.render_mode = None
        n_joints, n_obs = len(self.joint_names), len(self.observation_names)
        self.single_action_space = spaces.Box(-1.0, 1.0, (n_joints,), np.float64)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float64)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._ended = np.zeros(num_envs, dtype=bool)
        self._all = np.arange(num_envs)

    def _reset_ids(self, ids: np.ndarray, options: dict[str, Any] | None) -> np.ndarray:
        return start_episodes(self.episodes, self.variants, ids, options, self.np_random)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self._reset_ids(self._all, options)
        self._ended[:] = False
        return obs, _with_masks({"copy": self.episodes.copy.copy()}, self.num_envs)

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        result = self.episodes.step(np.asarray(actions, dtype=np.float64))
        obs, reward = result.observation, result.reward
        terminated, truncated = result.terminated.copy(), result.truncated.copy()
        ended = np.flatnonzero(self._ended)
        if len(ended):  # NEXT_STEP autoreset: this step restarts them, its action unused
            obs[ended] = self._reset_ids(ended, None)
            reward[ended] = 0.0
            terminated[ended] = truncated[ended] = False
        self._ended = terminated | truncated
        info = {"fitness": result.score, "diverged": result.diverged}
        return obs, reward, terminated, truncated, _with_masks(info, self.num_envs)


def _with_masks(info: dict[str, np.ndarray], num_envs: int) -> dict[str, np.ndarray]:
    """Gymnasium's vector info: each key's values and, as ``_key``, which sub-environments
    have one (all of them: every step reports every key)."""
    masks = {f"_{key}": np.ones(num_envs, dtype=bool) for key in info}
    return {**info, **masks}
