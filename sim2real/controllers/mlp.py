"""A small tanh network: observations in, PD targets out (paper, sections 7 and 8).

``targets = center + half_range * tanh(W_L ... tanh(W_1 (obs / scale) + b_1) ... + b_L)``

so every output lies inside its joint's range. ``scale`` (one per input, in the
input's unit) brings each observation to order 1, so that one bound on the weights
suits inputs as different as a lean [rad] and a speed [m/s]. The annealed parameters are the
weights and biases, layer by layer; each is bounded by ``weight_limit``.
Batched: B parameter vectors and B observations in one call.

This module is the MLP's whole registry entry (``CONTROLLER``, at the end): its
``[controller]`` section (``MlpConfig``), the controller, its rebuild from a policy
file and its ONNX graph.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from sim2real.config.toml_table import TomlTable
from sim2real.controllers.entry import ControllerType
from sim2real.errors import ConfigError, PolicyMismatchError
from sim2real.optim import ParameterSpace

if TYPE_CHECKING:
    import onnx


@dataclass(frozen=True)
class MlpConfig:
    """``[controller]`` of ``type = "mlp"``: the network's inputs, layers and bounds.

    Attributes:
        observations: the task's features the network reads, in order.
        observation_scale: each input is divided by its scale (in the input's unit).
        hidden: sizes of the hidden layers. weight_limit: bound on every weight and bias.
        init_scale: initial weights are drawn in [-init_scale, init_scale].
    """

    observations: tuple[str, ...]
    observation_scale: tuple[float, ...]
    hidden: tuple[int, ...] = (4,)
    weight_limit: float = 4.0
    init_scale: float = 0.5
    type: str = field(default="mlp", init=False)


def parse_config(table: TomlTable) -> MlpConfig:
    """Read the MLP's keys of a ``[controller]`` table."""
    observations = table.data.pop("observations", None)
    if (
        not isinstance(observations, list)
        or not observations
        or not all(isinstance(o, str) for o in observations)
    ):
        raise ConfigError(f"{table.where('observations')}: expected a list of names")
    scale = table.data.pop("observation_scale", [1.0] * len(observations))
    if (
        not isinstance(scale, list)
        or len(scale) != len(observations)
        or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in scale)
        or not all(v > 0 for v in scale)
    ):
        raise ConfigError(
            f"{table.where('observation_scale')}: expected {len(observations)} numbers > 0 "
            f"(one per observation, in its unit), got {scale!r}"
        )
    hidden = table.data.pop("hidden", list(MlpConfig.hidden))
    if not isinstance(hidden, list) or not all(
        isinstance(h, int) and not isinstance(h, bool) and h >= 1 for h in hidden
    ):
        raise ConfigError(f"{table.where('hidden')}: expected a list of layer sizes >= 1")
    return MlpConfig(
        observations=tuple(observations),
        observation_scale=tuple(float(v) for v in scale),
        hidden=tuple(hidden),
        weight_limit=table.number("weight_limit", MlpConfig.weight_limit, positive=True),
        init_scale=table.number("init_scale", MlpConfig.init_scale, low=0.0),
    )


class MLPController:
    """Inputs -> tanh hidden layer(s) -> tanh outputs scaled to the joint ranges.

    Args:
        joint_names: the outputs, in actuator order.
        joint_range: (n_joints, 2) joint limits [rad].
        observation_names: the inputs, in order.
        hidden: sizes of the hidden layers, e.g. (4,).
        weight_limit: bound on every weight and bias.
        init_scale: initial weights are drawn uniformly in [-init_scale, init_scale].
        observation_scale: each input is divided by its scale (default 1).
    """

    type_name = "mlp"
    open_loop = False

    def __init__(
        self,
        joint_names: tuple[str, ...],
        joint_range: np.ndarray,
        observation_names: tuple[str, ...],
        hidden: tuple[int, ...] = (4,),
        weight_limit: float = 4.0,
        init_scale: float = 0.5,
        observation_scale: tuple[float, ...] | None = None,
    ) -> None:
        self.joint_names = tuple(joint_names)
        self.joint_range = np.asarray(joint_range, dtype=np.float64).reshape(-1, 2)
        self.observation_names = tuple(observation_names)
        if not self.observation_names:
            raise ConfigError("mlp controller: it needs at least one observation")
        n_obs = len(self.observation_names)
        scale = (1.0,) * n_obs if observation_scale is None else tuple(observation_scale)
        if len(scale) != n_obs or not all(v > 0 for v in scale):
            raise ConfigError(
                f"mlp controller: observation_scale needs {n_obs} numbers > 0, got {list(scale)}"
            )
        self.observation_scale = np.asarray(scale, dtype=np.float64)
        self.hidden = tuple(int(h) for h in hidden)
        if any(h < 1 for h in self.hidden):
            raise ConfigError(f"mlp controller: hidden sizes must be >= 1, got {self.hidden}")
        self.weight_limit = float(weight_limit)
        self.init_scale = float(init_scale)
        sizes = (len(self.observation_names), *self.hidden, len(self.joint_names))
        self.shapes = [(sizes[i + 1], sizes[i]) for i in range(len(sizes) - 1)]
        self.center = self.joint_range.mean(axis=1)
        self.half_range = 0.5 * (self.joint_range[:, 1] - self.joint_range[:, 0])
        self.space = self._build_space()

    def _build_space(self) -> ParameterSpace:
        names, groups = [], []
        for layer, (n_out, n_in) in enumerate(self.shapes, start=1):
            names += [f"w{layer}[{o}][{i}]" for o in range(n_out) for i in range(n_in)]
            groups += ["weight"] * (n_out * n_in)
            names += [f"b{layer}[{o}]" for o in range(n_out)]
            groups += ["bias"] * n_out
        n = len(names)
        return ParameterSpace(
            names=tuple(names),
            groups=tuple(groups),
            lower=np.full(n, -self.weight_limit),
            upper=np.full(n, self.weight_limit),
            periodic=np.zeros(n, dtype=bool),
        )

    def layers(self, params: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """(W (B, out, in), b (B, out)) per layer, from (B, n_params) params."""
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        out, k = [], 0
        for n_out, n_in in self.shapes:
            weight = params[:, k : k + n_out * n_in].reshape(-1, n_out, n_in)
            k += n_out * n_in
            bias = params[:, k : k + n_out]
            k += n_out
            out.append((weight, bias))
        return out

    def targets(self, params: np.ndarray, obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Targets [rad], (B, J), for params (B, n) and observations (B, n_obs)."""
        del t
        h = np.atleast_2d(np.asarray(obs, dtype=np.float64)) / self.observation_scale
        for weight, bias in self.layers(params):
            h = np.tanh(np.einsum("boi,bi->bo", weight, h) + bias)
        return self.center + self.half_range * h

    def initial_params(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-self.init_scale, self.init_scale, self.space.size)

    def hyperparameters(self) -> dict[str, Any]:
        return {
            "observation_names": list(self.observation_names),
            "observation_scale": self.observation_scale.tolist(),
            "hidden": list(self.hidden),
            "weight_limit": self.weight_limit,
            "joint_range": self.joint_range.tolist(),
        }

    def params_to_json(self, params: np.ndarray) -> dict[str, Any]:
        return {
            "layers": [
                {"weight": w[0].tolist(), "bias": b[0].tolist()} for w, b in self.layers(params)
            ]
        }

    def params_from_json(self, data: dict[str, Any]) -> np.ndarray:
        try:
            layers = data["layers"]
            parts = []
            for (n_out, n_in), layer in zip(self.shapes, layers, strict=True):
                weight = np.asarray(layer["weight"], dtype=np.float64)
                bias = np.asarray(layer["bias"], dtype=np.float64)
                if weight.shape != (n_out, n_in) or bias.shape != (n_out,):
                    raise ValueError(
                        f"layer shapes {weight.shape}/{bias.shape}, expected ({n_out}, {n_in})"
                    )
                parts += [weight.ravel(), bias]
        except (KeyError, TypeError, ValueError) as exc:
            raise PolicyMismatchError(f"MLP params are malformed: {exc}") from exc
        return np.concatenate(parts)


# --- registry entry -------------------------------------------------------------------


def build(
    config: MlpConfig, joint_names: tuple[str, ...], joint_range: np.ndarray
) -> MLPController:
    """The MLP a task.toml configures, for a scene's joints and ranges [rad]."""
    return MLPController(
        joint_names,
        joint_range,
        config.observations,
        hidden=config.hidden,
        weight_limit=config.weight_limit,
        init_scale=config.init_scale,
        observation_scale=config.observation_scale or None,
    )


def from_hyperparameters(joint_names: tuple[str, ...], hyper: Mapping[str, Any]) -> MLPController:
    """The MLP of a policy file, from its ``hyperparameters``."""
    try:
        return MLPController(
            joint_names,
            np.asarray(hyper["joint_range"], dtype=np.float64),
            tuple(hyper["observation_names"]),
            hidden=tuple(hyper["hidden"]),
            weight_limit=float(hyper["weight_limit"]),
            observation_scale=tuple(hyper["observation_scale"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyMismatchError(f"MLP hyper-parameters are incomplete: {exc}") from exc


def onnx_graph(controller: MLPController, params: np.ndarray) -> onnx.GraphProto:
    """The MLP with ``params`` as a graph ``observation (1, n_obs) -> targets (J,) [rad]``:
    Div by the scales, then MatMul, Add, Tanh per layer, then the scaling to the joint ranges."""
    from onnx import TensorProto, helper, numpy_helper

    initializers = [numpy_helper.from_array(controller.observation_scale.copy(), "obs_scale")]
    nodes = [helper.make_node("Div", ["observation", "obs_scale"], ["scaled_obs"])]
    current = "scaled_obs"
    for index, (weight, bias) in enumerate(controller.layers(params), start=1):
        initializers += [
            numpy_helper.from_array(weight[0].T.copy(), f"w{index}"),
            numpy_helper.from_array(bias[0].copy(), f"b{index}"),
        ]
        nodes += [
            helper.make_node("MatMul", [current, f"w{index}"], [f"z{index}"]),
            helper.make_node("Add", [f"z{index}", f"b{index}"], [f"a{index}"]),
            helper.make_node("Tanh", [f"a{index}"], [f"h{index}"]),
        ]
        current = f"h{index}"
    n_joints = len(controller.joint_names)
    initializers += [
        numpy_helper.from_array(controller.half_range.copy(), "half_range"),
        numpy_helper.from_array(controller.center.copy(), "center"),
        numpy_helper.from_array(np.array([n_joints], dtype=np.int64), "out_shape"),
    ]
    nodes += [
        helper.make_node("Mul", [current, "half_range"], ["scaled"]),
        helper.make_node("Add", ["scaled", "center"], ["targets_2d"]),
        helper.make_node("Reshape", ["targets_2d", "out_shape"], ["targets"]),
    ]
    n_obs = len(controller.observation_names)
    return helper.make_graph(
        nodes,
        "mlp",
        [helper.make_tensor_value_info("observation", TensorProto.DOUBLE, [1, n_obs])],
        [helper.make_tensor_value_info("targets", TensorProto.DOUBLE, [n_joints])],
        initializers,
    )


CONTROLLER = ControllerType(
    name="mlp",
    parse_config=parse_config,
    build=build,
    from_hyperparameters=from_hyperparameters,
    onnx_graph=onnx_graph,
    # a policy may read other inputs through other layers than its task.toml's (``sim2real
    # ppo`` of a fresh network with --hidden and --observe-joints)
    policy_settable=("observations", "observation_scale", "hidden"),
    policy_keys={"observations": "observation_names"},
)
