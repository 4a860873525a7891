"""The controller types, by name: the one place a ``[controller] type`` is looked up.

Each type's module holds its whole entry (``fdc.CONTROLLER``, ``mlp.CONTROLLER``): the
``[controller]`` section it reads, the controller and its parameter space, its rebuild
from a policy file and its ONNX graph. Adding a controller type: write its module with
its ``CONTROLLER`` and add that to ``CONTROLLERS`` below.

The passive ``hold`` controller (``evaluate --passive``) is no entry: a task.toml cannot
choose it, it has no parameters to save and is never exported.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from sim2real.config.toml_table import TomlTable
from sim2real.controllers import fdc, mlp
from sim2real.controllers.base import Controller
from sim2real.controllers.entry import ControllerConfig, ControllerType
from sim2real.errors import ConfigError, PolicyMismatchError

if TYPE_CHECKING:
    import onnx

#: every controller type, by its ``[controller] type`` name
CONTROLLERS: Mapping[str, ControllerType] = {
    entry.name: entry for entry in (fdc.CONTROLLER, mlp.CONTROLLER)
}


def controller_config(table: TomlTable) -> ControllerConfig:
    """Validate a task.toml's ``[controller]`` table (``TaskConfig.controller``).

    Reads a copy, so the task's table stays unread. Errors name the file and the key.
    """
    table = table.copy()
    kind = table.string("type")
    entry = CONTROLLERS.get(kind)
    if entry is None:
        raise ConfigError(
            f"unknown controller type {kind!r}; valid types: {', '.join(CONTROLLERS)}"
        )
    config = entry.parse_config(table)
    table.finish()
    return config


def make_controller(
    config: ControllerConfig, joint_names: tuple[str, ...], joint_range: np.ndarray
) -> Controller:
    """The controller ``config`` describes, for these joints and their ranges (J, 2) [rad]."""
    return CONTROLLERS[config.type].build(config, joint_names, joint_range)


def rebuild_controller(
    kind: str, joint_names: tuple[str, ...], hyperparameters: Mapping[str, Any]
) -> Controller:
    """The controller a policy file of controller type ``kind`` was saved from.

    Raises:
        PolicyMismatchError: an unknown type, or incomplete hyper-parameters.
    """
    entry = CONTROLLERS.get(kind)
    if entry is None:
        raise PolicyMismatchError(
            f"cannot rebuild a {kind!r} controller; known types: {', '.join(CONTROLLERS)}"
        )
    return entry.from_hyperparameters(joint_names, hyperparameters)


def onnx_graph(controller: Controller, params: np.ndarray) -> onnx.GraphProto:
    """The ONNX graph of ``controller`` with one parameter vector ``params`` (n,)."""
    entry = CONTROLLERS.get(controller.type_name)
    if entry is None:
        raise ConfigError(f"no ONNX export for {controller.type_name!r} controllers")
    return entry.onnx_graph(controller, params)


def policy_settable(kind: str) -> tuple[str, ...]:
    """The ``hyperparameters`` keys of the config fields a policy file of controller type
    ``kind`` may set for itself (``ControllerType.policy_settable``, named as
    ``policy_keys`` says); () for an unknown type."""
    entry = CONTROLLERS.get(kind)
    if entry is None:
        return ()
    return tuple(entry.policy_keys.get(name, name) for name in entry.policy_settable)


def policy_settings(kind: str, hyperparameters: Mapping[str, Any]) -> dict[str, Any]:
    """The config fields a policy file of controller type ``kind`` sets for itself
    (``ControllerType.policy_settable``), from its ``hyperparameters`` (lists as tuples);
    {} for an unknown type or when it has none of them."""
    entry = CONTROLLERS.get(kind)
    if entry is None:
        return {}
    out: dict[str, Any] = {}
    for name in entry.policy_settable:
        key = entry.policy_keys.get(name, name)
        if key in hyperparameters:
            value = hyperparameters[key]
            out[name] = tuple(value) if isinstance(value, list) else value
    return out
