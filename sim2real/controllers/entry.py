"""What a controller type brings to the registry: its config, builders and ONNX graph.

Each controller module (``fdc.py``, ``mlp.py``) defines one ``ControllerType`` named
``CONTROLLER``; ``registry.py`` lists them. Nothing dispatches on the type's name
anywhere else.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from sim2real.config.toml_table import TomlTable
from sim2real.controllers.base import Controller

if TYPE_CHECKING:
    import onnx


class ControllerConfig(Protocol):
    """A controller type's validated ``[controller]`` section (a frozen dataclass)."""

    #: the ``[controller] type`` this section is for
    type: str


@dataclass(frozen=True)
class ControllerType:
    """One controller type: everything the rest of sim2real needs to know of it.

    Attributes:
        name: the ``[controller] type`` of task.toml and ``controller.type`` of policy files.
        parse_config: reads the ``[controller]`` table (all keys but ``type``, which the
            registry has read) into the type's config; it does not call ``finish``.
        build: (config, joint_names, joint_range (J, 2) [rad]) -> the controller, with its
            parameter space, for a scene's joints.
        from_hyperparameters: (joint_names, a policy file's ``hyperparameters``) -> the
            controller that wrote them; raises PolicyMismatchError when they are incomplete.
        onnx_graph: (controller, one parameter vector (n,)) -> the ONNX graph of the
            controller with those parameters: inputs ``time`` (1,) [s] for an open-loop
            controller, ``observation`` (1, n_obs) otherwise; output ``targets`` (J,) [rad].
        policy_settable: fields of the config a policy file may hold other values of than
            its task.toml (FDC: ``anneal_frequency``, so a policy whose frequency was
            annealed runs on a task that keeps it fixed); the character a policy runs on
            takes them from the policy's ``hyperparameters``
            (``sim.character.load_policy_character``).
        policy_keys: the ``hyperparameters`` key of a settable field where it is named
            otherwise (MLP: the field ``observations`` is ``observation_names``).
    """

    name: str
    parse_config: Callable[[TomlTable], ControllerConfig]
    build: Callable[[Any, tuple[str, ...], np.ndarray], Controller]
    from_hyperparameters: Callable[[tuple[str, ...], Mapping[str, Any]], Controller]
    onnx_graph: Callable[[Any, np.ndarray], onnx.GraphProto]
    policy_settable: tuple[str, ...] = ()
    policy_keys: Mapping[str, str] = field(default_factory=dict)
