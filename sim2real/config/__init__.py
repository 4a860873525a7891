"""Configuration files: a small TOML-table validator and the task.toml schema.

Each controller type validates its own ``[controller]`` section
(``sim2real.controllers.registry``); rig files are read by ``sim2real.rig``.
"""

from sim2real.config.task import (
    HISTORY_S,
    RANDOMIZE_SCORES,
    STEP_GROUPS,
    AnnealConfig,
    FitnessConfig,
    RandomizeConfig,
    TaskConfig,
    UrdfConfig,
    latency_fits_history,
    load_task,
    steps_physics_evenly,
)
from sim2real.config.toml_table import TomlTable, read_toml

__all__ = [
    "HISTORY_S",
    "RANDOMIZE_SCORES",
    "STEP_GROUPS",
    "AnnealConfig",
    "FitnessConfig",
    "RandomizeConfig",
    "TaskConfig",
    "TomlTable",
    "UrdfConfig",
    "latency_fits_history",
    "load_task",
    "read_toml",
    "steps_physics_evenly",
]
