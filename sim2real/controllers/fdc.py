"""Frequency-domain controller (FDC), the spider's pattern generator (paper, section 6).

For each actuated joint j::

    target_j(t) = offset_j + sum_{k=1..K} a_jk * sin(2 pi k f t + phi_jk)

clipped to the joint's range. Amplitudes, phases and offsets are annealed; K and f
come from task.toml and f may be annealed too. It depends only on time, so it is
open loop: a whole episode of targets can be computed up front.

This module is the FDC's whole registry entry (``CONTROLLER``, at the end): its
``[controller]`` section (``FdcConfig``), the controller, its rebuild from a policy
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


#: an amplitude's upper bound, as a fraction of its joint's range, unless a task or run
#: says otherwise (``amplitude_limit``); policy files record another value only
DEFAULT_AMPLITUDE_LIMIT = 0.5
#: the one ``sim2real adapt``'s fine-tunes use: room for the squarer wave a soft or laggy
#: rig's servos need to swing as far
ADAPT_AMPLITUDE_LIMIT = 1.0
#: the widest ``amplitude_limit`` accepted: a harmonic spanning twice the joint's range
MAX_AMPLITUDE_LIMIT = 2.0


@dataclass(frozen=True)
class FdcConfig:
    """``[controller]`` of ``type = "fdc"``: K, f and how the parameters start.

    Attributes:
        harmonics: K, sines per joint. frequency_hz: f [Hz] (the start value when annealed).
        anneal_frequency: whether f is annealed too, within frequency_range_hz [Hz].
        init_amplitude: initial amplitudes are drawn in [0, this] [rad].
        amplitude_limit: the largest amplitude of each harmonic, as a fraction of its
            joint's range (0.5: one sine alone spans the range; above it the sum clips at
            the range, a squarer wave that swings a soft servo farther).
    """

    harmonics: int = 2
    frequency_hz: float = 1.0
    anneal_frequency: bool = False
    frequency_range_hz: tuple[float, float] = (0.25, 4.0)
    init_amplitude: float = 0.1
    amplitude_limit: float = DEFAULT_AMPLITUDE_LIMIT
    type: str = field(default="fdc", init=False)


def parse_config(table: TomlTable) -> FdcConfig:
    """Read the FDC's keys of a ``[controller]`` table."""
    default = FdcConfig()
    return FdcConfig(
        harmonics=table.integer("harmonics", default.harmonics, low=1),
        frequency_hz=table.number("frequency_hz", default.frequency_hz, positive=True),
        anneal_frequency=table.boolean("anneal_frequency", default.anneal_frequency),
        frequency_range_hz=table.pair("frequency_range_hz", default.frequency_range_hz),
        init_amplitude=table.number("init_amplitude", default.init_amplitude, low=0.0),
        amplitude_limit=table.number(
            "amplitude_limit", default.amplitude_limit, high=MAX_AMPLITUDE_LIMIT, positive=True
        ),
    )


class FrequencyDomainController:
    """Sums of sines per joint, batched over parameter vectors.

    Args:
        joint_names: actuated joints, in actuator order.
        joint_range: (n_joints, 2) lower and upper joint limits [rad].
        harmonics: K, the number of sines per joint.
        frequency_hz: f, the base frequency [Hz] (the start value when annealed).
        anneal_frequency: whether f is one more annealed parameter.
        frequency_range_hz: bounds of f when annealed [Hz].
        init_amplitude: initial amplitudes are drawn uniformly in [0, this] [rad].
        amplitude_limit: each amplitude's upper bound, as a fraction of its joint's range.
    """

    type_name = "fdc"
    open_loop = True
    observation_names: tuple[str, ...] = ()

    def __init__(
        self,
        joint_names: tuple[str, ...],
        joint_range: np.ndarray,
        harmonics: int,
        frequency_hz: float,
        anneal_frequency: bool = False,
        frequency_range_hz: tuple[float, float] = (0.25, 4.0),
        init_amplitude: float = 0.1,
        amplitude_limit: float = DEFAULT_AMPLITUDE_LIMIT,
    ) -> None:
        self.joint_names = tuple(joint_names)
        self.joint_range = np.asarray(joint_range, dtype=np.float64).reshape(-1, 2)
        if len(self.joint_names) != len(self.joint_range):
            raise ConfigError("FDC: one joint range per joint name is required")
        self.harmonics = int(harmonics)
        self.frequency_hz = float(frequency_hz)
        self.anneal_frequency = bool(anneal_frequency)
        self.frequency_range_hz = (float(frequency_range_hz[0]), float(frequency_range_hz[1]))
        self.init_amplitude = float(init_amplitude)
        self.amplitude_limit = float(amplitude_limit)
        if not 0.0 < self.amplitude_limit <= MAX_AMPLITUDE_LIMIT:
            raise ConfigError(
                f"FDC: amplitude_limit {amplitude_limit} must lie in (0, {MAX_AMPLITUDE_LIMIT}]"
            )
        self.space = self._build_space()
        n_j, n_k = len(self.joint_names), self.harmonics
        self._slices = {
            "offset": slice(0, n_j),
            "amplitude": slice(n_j, n_j + n_j * n_k),
            "phase": slice(n_j + n_j * n_k, n_j + 2 * n_j * n_k),
        }
        self._k = np.arange(1, n_k + 1, dtype=np.float64)

    def _build_space(self) -> ParameterSpace:
        names: list[str] = []
        groups: list[str] = []
        lower: list[float] = []
        upper: list[float] = []
        periodic: list[bool] = []
        lo, hi = self.joint_range[:, 0], self.joint_range[:, 1]

        def add(name: str, group: str, low: float, high: float, wraps: bool = False) -> None:
            names.append(name)
            groups.append(group)
            lower.append(low)
            upper.append(high)
            periodic.append(wraps)

        for j, joint in enumerate(self.joint_names):
            add(f"offset[{joint}]", "offset", lo[j], hi[j])
        for j, joint in enumerate(self.joint_names):
            for k in range(1, self.harmonics + 1):
                limit = self.amplitude_limit * (hi[j] - lo[j])
                add(f"amplitude[{joint}][{k}]", "amplitude", 0.0, limit)
        for joint in self.joint_names:
            for k in range(1, self.harmonics + 1):
                add(f"phase[{joint}][{k}]", "phase", 0.0, 2.0 * np.pi, wraps=True)
        if self.anneal_frequency:
            add("frequency_hz", "frequency", *self.frequency_range_hz)
        return ParameterSpace(
            names=tuple(names),
            groups=tuple(groups),
            lower=np.array(lower),
            upper=np.array(upper),
            periodic=np.array(periodic),
        )

    # --- evaluation -------------------------------------------------------------------

    def unpack(self, params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Split (B, n) params into offset (B, J), amplitude (B, J, K), phase (B, J, K), f (B,)."""
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        batch, n_j, n_k = params.shape[0], len(self.joint_names), self.harmonics
        offset = params[:, self._slices["offset"]]
        amplitude = params[:, self._slices["amplitude"]].reshape(batch, n_j, n_k)
        phase = params[:, self._slices["phase"]].reshape(batch, n_j, n_k)
        frequency = params[:, -1] if self.anneal_frequency else np.full(batch, self.frequency_hz)
        return offset, amplitude, phase, frequency

    def targets(self, params: np.ndarray, obs: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Target angles [rad], (B, J), at times t [s] (B,); obs is ignored (open loop)."""
        del obs
        offset, amplitude, phase, frequency = self.unpack(params)
        t = np.broadcast_to(np.asarray(t, dtype=np.float64), frequency.shape)
        angle = 2.0 * np.pi * (frequency * t)[:, None, None] * self._k + phase
        raw = offset + np.sum(amplitude * np.sin(angle), axis=-1)
        return np.clip(raw, self.joint_range[:, 0], self.joint_range[:, 1])

    def trajectory(self, params: np.ndarray, times: np.ndarray) -> np.ndarray:
        """Targets [rad] for every time in ``times`` (T,) [s]: shape (B, T, J)."""
        offset, amplitude, phase, frequency = self.unpack(params)
        times = np.asarray(times, dtype=np.float64)
        # (B, T, 1, 1) * (K,) + (B, 1, J, K)
        angle = (
            2.0 * np.pi * (frequency[:, None] * times[None, :])[:, :, None, None] * self._k
            + phase[:, None]
        )
        raw = offset[:, None] + np.sum(amplitude[:, None] * np.sin(angle), axis=-1)
        return np.clip(raw, self.joint_range[:, 0], self.joint_range[:, 1])

    # --- parameters -------------------------------------------------------------------

    def initial_params(self, rng: np.random.Generator) -> np.ndarray:
        """Offsets 0 (clipped into range), amplitudes in [0, init_amplitude], random phases."""
        n_j, n_k = len(self.joint_names), self.harmonics
        params = np.zeros(self.space.size)
        params[self._slices["amplitude"]] = rng.uniform(0.0, self.init_amplitude, n_j * n_k)
        params[self._slices["phase"]] = rng.uniform(0.0, 2.0 * np.pi, n_j * n_k)
        if self.anneal_frequency:
            params[-1] = self.frequency_hz
        return self.space.project(params)

    def hyperparameters(self) -> dict[str, Any]:
        """The settings a policy file records (``amplitude_limit`` only when it is not the
        default, so that policy files written before it existed still match)."""
        hyper: dict[str, Any] = {
            "harmonics": self.harmonics,
            "frequency_hz": self.frequency_hz,
            "anneal_frequency": self.anneal_frequency,
            "frequency_range_hz": list(self.frequency_range_hz),
            "joint_range": self.joint_range.tolist(),
        }
        if self.amplitude_limit != DEFAULT_AMPLITUDE_LIMIT:
            hyper["amplitude_limit"] = self.amplitude_limit
        return hyper

    def params_to_json(self, params: np.ndarray) -> dict[str, Any]:
        offset, amplitude, phase, frequency = self.unpack(params)
        return {
            "offset": offset[0].tolist(),
            "amplitude": amplitude[0].tolist(),
            "phase": phase[0].tolist(),
            "frequency_hz": float(frequency[0]),
        }

    def params_from_json(self, data: dict[str, Any]) -> np.ndarray:
        n_j, n_k = len(self.joint_names), self.harmonics
        try:
            offset = np.asarray(data["offset"], dtype=np.float64)
            amplitude = np.asarray(data["amplitude"], dtype=np.float64)
            phase = np.asarray(data["phase"], dtype=np.float64)
            frequency = float(data["frequency_hz"])
        except (KeyError, TypeError, ValueError) as exc:
            raise PolicyMismatchError(f"FDC params are malformed: {exc}") from exc
        if offset.shape != (n_j,) or amplitude.shape != (n_j, n_k) or phase.shape != (n_j, n_k):
            raise PolicyMismatchError(
                f"FDC params have shapes offset {offset.shape}, amplitude {amplitude.shape}, "
                f"phase {phase.shape}; expected ({n_j},), ({n_j}, {n_k}), ({n_j}, {n_k})"
            )
        if not self.anneal_frequency and frequency != self.frequency_hz:
            raise PolicyMismatchError(
                f"FDC params use f = {frequency} Hz but the controller is fixed at "
                f"{self.frequency_hz} Hz"
            )
        limit = self.space.upper[self._slices["amplitude"]].reshape(n_j, n_k)  # the bounds
        over = np.flatnonzero(np.any(amplitude > limit + 1e-12, axis=1))
        if len(over):
            j = int(over[0])
            raise PolicyMismatchError(
                f"FDC amplitude {amplitude[j].max():.4g} rad of joint {self.joint_names[j]!r} "
                f"is above the controller's amplitude_limit {self.amplitude_limit} of its "
                f"range ({limit[j, 0]:.4g} rad); run with --amplitude-limit as large as the "
                "policy's"
            )
        parts = [offset, amplitude.ravel(), phase.ravel()]
        if self.anneal_frequency:
            parts.append(np.array([frequency]))
        return np.concatenate(parts)


# --- registry entry -------------------------------------------------------------------


def build(
    config: FdcConfig, joint_names: tuple[str, ...], joint_range: np.ndarray
) -> FrequencyDomainController:
    """The FDC a task.toml configures, for a scene's joints and ranges [rad]."""
    return FrequencyDomainController(
        joint_names,
        joint_range,
        harmonics=config.harmonics,
        frequency_hz=config.frequency_hz,
        anneal_frequency=config.anneal_frequency,
        frequency_range_hz=config.frequency_range_hz,
        init_amplitude=config.init_amplitude,
        amplitude_limit=config.amplitude_limit,
    )


def from_hyperparameters(
    joint_names: tuple[str, ...], hyper: Mapping[str, Any]
) -> FrequencyDomainController:
    """The FDC of a policy file, from its ``hyperparameters``."""
    try:
        return FrequencyDomainController(
            joint_names,
            np.asarray(hyper["joint_range"], dtype=np.float64),
            harmonics=int(hyper["harmonics"]),
            frequency_hz=float(hyper["frequency_hz"]),
            anneal_frequency=bool(hyper["anneal_frequency"]),
            frequency_range_hz=tuple(hyper["frequency_range_hz"]),
            amplitude_limit=float(hyper.get("amplitude_limit", DEFAULT_AMPLITUDE_LIMIT)),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyMismatchError(f"FDC hyper-parameters are incomplete: {exc}") from exc


def onnx_graph(controller: FrequencyDomainController, params: np.ndarray) -> onnx.GraphProto:
    """The FDC with ``params`` as a graph ``time (1,) [s] -> targets (J,) [rad]``::

        targets = min(max(offset + sum_k(a * sin(w * t + phi)), lower), upper)

    with ``w = 2 pi k f`` per joint and harmonic, so that t = 0 is the start of the episode.
    """
    from onnx import TensorProto, helper, numpy_helper

    offset, amplitude, phase, frequency = controller.unpack(params)
    n_joints, n_k = amplitude.shape[1:]
    k = np.arange(1, n_k + 1, dtype=np.float64)
    omega = (2.0 * np.pi * frequency[0] * np.ones((n_joints, 1)) * k).ravel()
    tensors = {
        "omega": omega,
        "phase": phase[0].ravel(),
        "amplitude": amplitude[0].ravel(),
        "offset": offset[0],
        "lower": controller.joint_range[:, 0].copy(),
        "upper": controller.joint_range[:, 1].copy(),
    }
    initializers = [
        numpy_helper.from_array(v.astype(np.float64), name) for name, v in tensors.items()
    ]
    initializers += [
        numpy_helper.from_array(np.array([n_joints, n_k], dtype=np.int64), "shape"),
        numpy_helper.from_array(np.array([1], dtype=np.int64), "sum_axis"),
    ]
    nodes = [
        helper.make_node("Mul", ["time", "omega"], ["wt"]),
        helper.make_node("Add", ["wt", "phase"], ["angle"]),
        helper.make_node("Sin", ["angle"], ["sine"]),
        helper.make_node("Mul", ["sine", "amplitude"], ["terms"]),
        helper.make_node("Reshape", ["terms", "shape"], ["terms_jk"]),
        helper.make_node("ReduceSum", ["terms_jk", "sum_axis"], ["wave"], keepdims=0),
        helper.make_node("Add", ["wave", "offset"], ["raw"]),
        helper.make_node("Max", ["raw", "lower"], ["above"]),
        helper.make_node("Min", ["above", "upper"], ["targets"]),
    ]
    return helper.make_graph(
        nodes,
        "fdc",
        [helper.make_tensor_value_info("time", TensorProto.DOUBLE, [1])],
        [helper.make_tensor_value_info("targets", TensorProto.DOUBLE, [n_joints])],
        initializers,
    )


CONTROLLER = ControllerType(
    name="fdc",
    parse_config=parse_config,
    build=build,
    from_hyperparameters=from_hyperparameters,
    onnx_graph=onnx_graph,
    policy_settable=("anneal_frequency", "amplitude_limit"),
)
