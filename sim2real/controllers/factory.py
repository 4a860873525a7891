"""Build the controller a task.toml names, for a scene's joints."""

from __future__ import annotations

import numpy as np

from sim2real.config import ControllerConfig
from sim2real.controllers.base import Controller
from sim2real.controllers.fdc import FrequencyDomainController
from sim2real.controllers.mlp import MLPController
from sim2real.errors import ConfigError

CONTROLLER_TYPES = ("fdc", "mlp")


def make_controller(
    config: ControllerConfig, joint_names: tuple[str, ...], joint_range: np.ndarray
) -> Controller:
    """The controller of ``[controller] type`` for these joints."""
    if config.type == "fdc":
        return FrequencyDomainController(
            joint_names,
            joint_range,
            harmonics=config.harmonics,
            frequency_hz=config.frequency_hz,
            anneal_frequency=config.anneal_frequency,
            frequency_range_hz=config.frequency_range_hz,
            init_amplitude=config.init_amplitude,
        )
    if config.type == "mlp":
        return MLPController(
            joint_names,
            joint_range,
            config.observations,
            hidden=config.hidden,
            weight_limit=config.weight_limit,
            init_scale=config.init_scale,
            observation_scale=config.observation_scale or None,
        )
    raise ConfigError(
        f"unknown controller type {config.type!r}; valid types: {', '.join(CONTROLLER_TYPES)}"
    )
