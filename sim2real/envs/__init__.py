"""Gymnasium environments of sim2real's characters (optional: ``pip install sim2real[envs]``).

Importing this package registers ``sim2real/Spider-v0``, ``sim2real/Cyclist-v0`` and
``sim2real/Snowboarder-v0`` with Gymnasium::

    import gymnasium as gym
    import sim2real.envs  # noqa: F401  (registers the ids)

    env = gym.make("sim2real/Spider-v0")
    envs = gym.make_vec("sim2real/Spider-v0", num_envs=16, vectorization_mode="vector_entry_point")
    robot = sim2real.envs.make("models/robot")  # any model folder, an imported one too

``gym.make("sim2real.envs:sim2real/Spider-v0")`` imports it by itself. The environments:
envs/env.py (one), envs/vector.py (many in one mujoco.batch), envs/episodes.py (how
actions, rewards and resets are made).
"""

import importlib.util

#: whether Gymnasium is installed (``wrap-onnx``, envs/wrap.py, does without it)
HAVE_GYMNASIUM = importlib.util.find_spec("gymnasium") is not None

if HAVE_GYMNASIUM:
    from sim2real.envs.env import Sim2RealEnv
    from sim2real.envs.registry import BUNDLED, make, make_vec, register_all
    from sim2real.envs.vector import Sim2RealVectorEnv

    register_all()

    __all__ = ["BUNDLED", "Sim2RealEnv", "Sim2RealVectorEnv", "make", "make_vec", "register_all"]
else:

    def __getattr__(name: str):
        from sim2real.errors import ConfigError

        raise ConfigError(
            f"sim2real.envs.{name} needs Gymnasium; install it with `pip install 'sim2real[envs]'`"
        )
