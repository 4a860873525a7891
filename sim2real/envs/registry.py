"""Gymnasium ids of the bundled characters, and ``make`` for any model folder."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym

from sim2real.characters import character_dir
from sim2real.envs.env import Sim2RealEnv
from sim2real.envs.vector import Sim2RealVectorEnv

#: Gymnasium id -> bundled character
BUNDLED = {
    "sim2real/Spider-v0": "spider",
    "sim2real/Cyclist-v0": "cyclist",
    "sim2real/Snowboarder-v0": "snowboarder",
}


def register_all() -> None:
    """Register the bundled characters' ids (once; importing sim2real.envs does it)."""
    for env_id, name in BUNDLED.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point="sim2real.envs.env:Sim2RealEnv",
            vector_entry_point="sim2real.envs.vector:Sim2RealVectorEnv",
            kwargs={"model": name},
            # the episode length is the task's own: the env truncates, no TimeLimit wrapper
            max_episode_steps=None,
        )


def make(model: str | Path, **kwargs: Any) -> Sim2RealEnv:
    """The environment of ``model``: a bundled character's name or a model folder (one
    with a task.toml: a URDF or an X3D import too). ``kwargs``: Sim2RealEnv's."""
    return Sim2RealEnv(character_dir(model), **kwargs)


def make_vec(model: str | Path, num_envs: int = 16, **kwargs: Any) -> Sim2RealVectorEnv:
    """``num_envs`` copies of ``model``'s environment in one mujoco.batch."""
    return Sim2RealVectorEnv(num_envs, character_dir(model), **kwargs)
