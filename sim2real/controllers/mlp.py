"""A small tanh network: observations in, PD targets out (paper, sections 7 and 8).

``targets = center + half_range * tanh(W_L ... tanh(W_1 (obs / scale) + b_1) ... + b_L)``

so every output lies inside its joint's range. ``scale`` (one per input, in the
input's unit) brings each observation to order 1, so that one bound on the weights
suits inputs as different as a lean [rad] and a speed [m/s]. The annealed parameters are the
weights and biases, layer by layer; each is bounded by ``weight_limit``.
Batched: B parameter vectors and B observations in one call.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from sim2real.controllers.base import ParameterSpace
from sim2real.errors import ConfigError, PolicyMismatchError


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
