"""Policy file -> ONNX graph, verified against the numpy controller before it is written.

The MLP becomes ``observation (1, n_obs) -> targets (J,)``: MatMul, Add, Tanh per
layer, then the scaling to the joint ranges.

The FDC becomes a graph from time [s] (a 1-element double tensor) to targets
[rad] in joint order::

    targets = min(max(offset + sum_k(a * sin(w * t + phi)), lower), upper)

with ``w = 2 pi k f`` per joint and harmonic, so that t = 0 is the start of the
episode at the model's ``home`` keyframe, exactly as ``sim2real evaluate`` runs
it. The graph carries metadata_props with exactly these keys: schema_version,
character, joint_names (JSON list), observation_names (JSON list), control_dt
[s], model_sha256, policy_sha256. ``export_policy`` evaluates the graph with
onnxruntime over a trajectory and refuses to write it unless it agrees with the
numpy controller to 1e-5 rad.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from sim2real.controllers.fdc import FrequencyDomainController
from sim2real.controllers.mlp import MLPController
from sim2real.errors import ConfigError, Sim2RealError
from sim2real.policy.controller import controller_from_policy
from sim2real.policy.onnx_policy import METADATA_KEYS, SCHEMA_VERSION
from sim2real.policy.policy_file import PolicyFile, load_policy

OPSET = 17
TOLERANCE_RAD = 1e-5


class ExportVerificationError(Sim2RealError):
    """onnxruntime and the numpy controller disagree; nothing was written."""


def fdc_graph(controller: FrequencyDomainController, params: np.ndarray) -> onnx.GraphProto:
    """The FDC with ``params`` as a graph ``time (1,) -> targets (J,)``."""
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


def mlp_graph(controller: MLPController, params: np.ndarray) -> onnx.GraphProto:
    """The MLP with ``params`` as a graph ``observation (1, n_obs) -> targets (J,)``."""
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


def policy_to_onnx(policy: PolicyFile, policy_sha256: str) -> onnx.ModelProto:
    """The ONNX model of a policy file, with its metadata."""
    controller, params = controller_from_policy(policy)
    if isinstance(controller, FrequencyDomainController):
        graph = fdc_graph(controller, params)
        observation_names: list[str] = []
    elif isinstance(controller, MLPController):
        graph = mlp_graph(controller, params)
        observation_names = list(controller.observation_names)
    else:
        raise ConfigError(f"no ONNX export for {policy.controller_type!r} controllers")
    model = helper.make_model(
        graph, opset_imports=[helper.make_opsetid("", OPSET)], producer_name="sim2real"
    )
    model.ir_version = 8  # readable by onnxruntime >= 1.10
    metadata = {
        "schema_version": str(SCHEMA_VERSION),
        "character": policy.character,
        "joint_names": json.dumps(list(policy.joint_names)),
        "observation_names": json.dumps(observation_names),
        "control_dt": repr(policy.control_dt),
        "model_sha256": policy.model_sha256,
        "policy_sha256": policy_sha256,
    }
    for key in METADATA_KEYS:
        entry = model.metadata_props.add()
        entry.key, entry.value = key, metadata[key]
    onnx.checker.check_model(model)
    return model


def verify(model: onnx.ModelProto, policy: PolicyFile, seconds: float = 20.0) -> float:
    """Max |onnxruntime - numpy| [rad]: over ``seconds`` of control steps for the FDC, over
    1000 observations drawn from a fixed seed for the MLP."""
    import onnxruntime as ort

    controller, params = controller_from_policy(policy)
    session = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    if isinstance(controller, MLPController):
        rng = np.random.default_rng(0)
        obs = rng.uniform(-3.0, 3.0, size=(1000, len(controller.observation_names)))
        expected = controller.targets(np.repeat(params[None], len(obs), axis=0), obs, None)
        got = np.stack([session.run(None, {"observation": o[None]})[0] for o in obs])
        return float(np.max(np.abs(got - expected)))
    times = np.arange(round(seconds / policy.control_dt)) * policy.control_dt
    expected = controller.trajectory(params[None], times)[0]
    got = np.stack([session.run(None, {"time": np.array([t])})[0] for t in times])
    return float(np.max(np.abs(got - expected)))


def export_policy(policy_path: Path, out: Path, force: bool = False) -> tuple[Path, float]:
    """Write the verified ONNX file of ``policy_path`` to ``out``; returns (out, max error)."""
    from sim2real.policy.policy_file import atomic_write_bytes

    out = Path(out)
    if out.exists() and not force:
        raise ConfigError(f"-o {out}: exists; choose another file or pass --force")
    policy = load_policy(policy_path)
    policy_sha = hashlib.sha256(Path(policy_path).read_bytes()).hexdigest()
    model = policy_to_onnx(policy, policy_sha)
    error = verify(model, policy)
    if not error <= TOLERANCE_RAD:
        raise ExportVerificationError(
            f"onnxruntime differs from the numpy controller by {error:.3g} rad (> "
            f"{TOLERANCE_RAD}); {out} was not written"
        )
    atomic_write_bytes(out, model.SerializeToString())
    return out, error
