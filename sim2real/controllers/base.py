"""The controller protocol; the bounded parameter space it anneals over is optim's."""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from sim2real.optim import ParameterSpace


class Controller(Protocol):
    """A batched PD-target controller.

    ``targets`` maps B parameter vectors, B observations and B times to B rows of
    target joint angles [rad], in ``joint_names`` order, clipped to the joint ranges.
    Controllers never output torques: the PD law lives in the MuJoCo position
    actuator and in the servo firmware.
    """

    type_name: str
    joint_names: tuple[str, ...]
    #: the task's features it reads, in order (empty for an open-loop controller)
    observation_names: tuple[str, ...]
    space: ParameterSpace
    open_loop: bool

    def targets(self, params: np.ndarray, obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Targets [rad], shape (B, n_joints), for params (B, n), obs (B, n_obs), t (B,) [s]."""
        ...

    def initial_params(self, rng: np.random.Generator) -> np.ndarray:
        """A starting parameter vector, drawn from ``rng``."""
        ...

    def hyperparameters(self) -> dict[str, Any]:
        """The settings (not annealed) that a policy file must record."""
        ...

    def params_to_json(self, params: np.ndarray) -> dict[str, Any]:
        """A readable, exact JSON form of one parameter vector."""
        ...

    def params_from_json(self, data: dict[str, Any]) -> np.ndarray:
        """Inverse of ``params_to_json``."""
        ...
