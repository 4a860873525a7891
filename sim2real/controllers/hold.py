"""The passive controller: every joint held at one fixed target (a baseline, not annealed).

``sim2real evaluate --passive`` runs it with the home keyframe's joint angles, so the
character keeps its pose with the same PD actuators but does nothing with them: what
the trained controller achieves beyond that is its own doing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim2real.optim import ParameterSpace


class HoldController:
    """Outputs ``targets`` [rad] (one per joint) whatever the state; no parameters."""

    type_name = "hold"
    open_loop = True
    observation_names: tuple[str, ...] = ()

    def __init__(self, joint_names: tuple[str, ...], targets: np.ndarray) -> None:
        self.joint_names = tuple(joint_names)
        self.hold = np.asarray(targets, dtype=np.float64).reshape(len(self.joint_names))
        empty = np.zeros(0)
        self.space = ParameterSpace((), (), empty, empty, np.zeros(0, dtype=bool))

    def targets(self, params: np.ndarray, obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        return np.repeat(self.hold[None], np.shape(t)[0], axis=0)

    def trajectory(self, params: np.ndarray, times: np.ndarray) -> np.ndarray:
        """(B, T, n_joints) targets for open-loop rollouts."""
        n = np.atleast_2d(params).shape[0]
        return np.broadcast_to(self.hold, (n, len(times), len(self.hold))).copy()

    def initial_params(self, rng: np.random.Generator) -> np.ndarray:
        return np.zeros(0)

    def hyperparameters(self) -> dict[str, Any]:
        return {"targets": self.hold.tolist()}

    def params_to_json(self, params: np.ndarray) -> dict[str, Any]:
        return {}

    def params_from_json(self, data: dict[str, Any]) -> np.ndarray:
        return np.zeros(0)
