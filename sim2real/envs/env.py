"""``Sim2RealEnv``: one character as a Gymnasium environment.

Action: (J,) float64 in [-1, 1], one per actuated joint in joint order (the model's
actuator order, ``joint_names``): the PD target ``center + half_range * a`` of the
joint's range [rad], held for one control step (``control_dt``, the task's).

Observation: (n_obs,) float64, named in ``observation_names``: by default the task's
named observations (``[controller] observations``: e.g. the cyclist's ``lean``,
``lean_rate``, ``speed``; none for the spider), then ``qpos:<joint>`` [rad] and
``qvel:<joint>`` [rad/s] of every actuated joint (sim/observations.py).

Reward: the change of the task's fitness over the step, so that an episode's return is
the fitness ``sim2real evaluate`` reports for it (envs/episodes.py); annealing
maximizes the same number.

Termination: the task's fall (the riders), or a diverged simulation. Truncation: the
task's ``episode_seconds`` (or ``seconds=``).

Reset: the home keyframe with ``evaluate``'s joint noise and start heading, lean and
speed, drawn from the env's ``np_random``; ``options={"trial": (seed, i)}`` is exactly
trial i of ``evaluate --seed seed``. With ``randomize=True`` each reset runs on one of
the task.toml's ``[randomize]`` copies (copy 0 nominal), chosen uniformly.

Version history: v0, the first.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim2real.envs.episodes import BatchEpisodes
from sim2real.envs.setup import ServoParams, build_character, start_episodes


class Sim2RealEnv(gym.Env):
    """A sim2real character (a bundled name or a model folder) as a Gymnasium env.

    Args:
        model: ``spider``, ``cyclist``, ``snowboarder``, or a model folder's path.
        terrain, terrain_seed: the ground (``sim2real characters`` lists terrains).
        servo_params: a servo-parameter file or a ServoDeviation (``--servo-params``).
        randomize: each reset on one of the ``[randomize]`` copies; ``randomize_seed``
            draws the copies as ``anneal --randomize --seed`` does.
        observations: observation names; None: the default (module docstring).
        seconds: episode length [s]; None: the task's.
        render_mode: None or ``"rgb_array"``.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(
        self,
        model: str | Path = "spider",
        terrain: str = "flat",
        terrain_seed: int = 0,
        servo_params: ServoParams = None,
        randomize: bool = False,
        randomize_seed: int = 0,
        observations: tuple[str, ...] | None = None,
        seconds: float | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: this env renders only 'rgb_array'")
        character, variants = build_character(
            model, terrain, terrain_seed, servo_params, randomize, randomize_seed
        )
        self.character, self.variants = character, variants
        self.episodes = BatchEpisodes(character, 1, 1, observations, seconds, variants)
        self.joint_names = character.scene.joint_names
        self.observation_names = self.episodes.observations.names
        self.control_dt = character.config.control_dt
        self.metadata = {**self.metadata, "render_fps": round(1.0 / self.control_dt)}
        self.render_mode = render_mode
        n_joints, n_obs = len(self.joint_names), len(self.observation_names)
        self.action_space = spaces.Box(-1.0, 1.0, (n_joints,), np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (n_obs,), np.float64)
        self._renderer = None
        self._ids = np.zeros(1, dtype=int)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = start_episodes(self.episodes, self.variants, self._ids, options, self.np_random)[0]
        return obs, {"copy": int(self.episodes.copy[0])}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        result = self.episodes.step(np.asarray(action, dtype=np.float64)[None])
        info = {"fitness": float(result.score[0]), "diverged": bool(result.diverged[0])}
        return (
            result.observation[0],
            float(result.reward[0]),
            bool(result.terminated[0]),
            bool(result.truncated[0]),
            info,
        )

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        from sim2real.envs.render import FrameRenderer

        model, data = self.episodes.get_data(0)
        if self._renderer is None:
            self._renderer = FrameRenderer(model, self.character.scene.root_body_id)
        return self._renderer.render(model, data)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
