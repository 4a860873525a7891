"""ONNX policies in simulation: ``sim2real evaluate POLICY.onnx``.

An ONNX policy (``sim2real export``'s, or one trained elsewhere and wrapped by
``sim2real wrap-onnx``) names its character, joints, control period and observations in
its metadata (policy/onnx_policy.py). ``onnx_character`` loads that character at the
policy's control period and checks the policy fits it (the model file's SHA-256, the joints);
its task then observes the policy's names (sim/observations.py), and ``OnnxController``
runs the graph through onnxruntime for every simulation at every control step.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sim2real.optim import ParameterSpace
from sim2real.policy.onnx_policy import OnnxPolicy
from sim2real.sim.character import Character, check_policy_model, load_character
from sim2real.sim.observations import ObservingTask


def onnx_character(policy: OnnxPolicy, terrain: str = "flat", seed: int = 0) -> Character:
    """The character ``policy`` runs on, at the policy's control period, observing what
    the policy reads.

    Raises:
        PolicyMismatchError: another model version or other joints than the character's.
    """
    character = load_character(policy.character, terrain, seed, control_dt=policy.control_dt)
    check_policy_model(
        character,
        f"{policy.path}:",
        policy.metadata.get("model_sha256", ""),
        policy.joint_names,
        policy.control_dt,
    )
    return replace(character, task=ObservingTask(character, policy.observation_names))


class OnnxController:
    """A Controller (controllers/base.py) that runs an ONNX policy, one simulation at a
    time; it has no parameters (``params`` is (B, 0))."""

    type_name = "onnx"
    open_loop = False

    def __init__(self, policy: OnnxPolicy) -> None:
        self.policy = policy
        self.joint_names = policy.joint_names
        self.observation_names = policy.observation_names
        self.space = ParameterSpace((), (), np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool))

    def targets(self, params: np.ndarray, obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        """(B, J) targets [rad]: the graph's output for each row of ``obs`` (B, n_obs) and
        each time ``t`` (B,) [s]."""
        obs = np.atleast_2d(obs)
        return np.stack([self.policy.targets(float(t[i]), obs[i]) for i in range(len(t))]).reshape(
            len(t), len(self.joint_names)
        )

    def initial_params(self, rng: np.random.Generator) -> np.ndarray:
        return np.zeros(0)

    def hyperparameters(self) -> dict:
        return {}

    def params_to_json(self, params: np.ndarray) -> dict:
        return {}

    def params_from_json(self, data: dict) -> np.ndarray:
        return np.zeros(0)
