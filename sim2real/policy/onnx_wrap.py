"""An ONNX policy trained elsewhere -> an ONNX policy sim2real deploys (``wrap-onnx``).

The source graph takes one observation vector (float or double, shape (n_obs,) or
(batch, n_obs)) and gives one normalized action per joint in [-1, 1], in the joint order
of ``sim2real.envs`` (the model's actuator order). The wrapped graph::

    observation (1, n_obs) double -> Cast -> [the source graph] -> Cast to double
        -> Reshape (1, J) -> Clip [-1, 1] -> * half_range + center -> targets (1, J) [rad]

maps the actions to PD targets exactly as the environment does (envs/episodes.py), and
carries the metadata an exported policy carries (policy/onnx_export.py: character,
joint_names, observation_names, control_dt, model_sha256; policy_sha256 is the source
file's SHA-256), plus ``wrapped_from`` (the source file's name). Numpy and onnx only:
the character-side checks (names, ranges) are sim2real.envs' (envs/wrap.py).
"""

from __future__ import annotations

import json

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

from sim2real.errors import ConfigError
from sim2real.policy.onnx_policy import SCHEMA_VERSION

#: the oldest default-domain opset the added nodes need (Clip with min/max inputs)
MIN_OPSET = 11
TOLERANCE_RAD = 1e-5
_FLOATS = (TensorProto.FLOAT, TensorProto.DOUBLE, TensorProto.FLOAT16)


def _dims(value: onnx.ValueInfoProto) -> list[int | None]:
    """Static dims of a tensor (None: symbolic or unknown)."""
    shape = value.type.tensor_type.shape
    return [d.dim_value if d.HasField("dim_value") else None for d in shape.dim]


def _listing(label: str, names: tuple[str, ...]) -> str:
    return f"{len(names)} {label}: {', '.join(names)}"


def _io(model: onnx.ModelProto, source: str) -> tuple[onnx.ValueInfoProto, onnx.ValueInfoProto]:
    graph = model.graph
    initializers = {i.name for i in graph.initializer}
    inputs = [i for i in graph.input if i.name not in initializers]
    if len(inputs) != 1 or len(graph.output) != 1:
        raise ConfigError(
            f"{source}: the graph has {len(inputs)} input(s) and {len(graph.output)} "
            "output(s); a policy takes one observation vector and gives one action vector"
        )
    for value, what in ((inputs[0], "input"), (graph.output[0], "output")):
        if value.type.tensor_type.elem_type not in _FLOATS:
            raise ConfigError(f"{source}: its {what} {value.name!r} is not a float tensor")
        if len(_dims(value)) not in (1, 2):
            raise ConfigError(
                f"{source}: its {what} {value.name!r} has shape {_dims(value)}; a policy's "
                "is (n,) or (batch, n)"
            )
    opset = max((o.version for o in model.opset_import if o.domain in ("", "ai.onnx")), default=0)
    if opset < MIN_OPSET:
        raise ConfigError(
            f"{source}: opset {opset}; wrap-onnx needs {MIN_OPSET} or newer (convert it with "
            "onnx.version_converter.convert_version)"
        )
    return inputs[0], graph.output[0]


def check_sizes(
    model: onnx.ModelProto,
    source: str,
    observation_names: tuple[str, ...],
    joint_names: tuple[str, ...],
    character: str,
) -> None:
    """Refuse a graph whose static input or output size differs from the env's, naming
    the observations or the joints it should have."""
    inp, out = _io(model, source)
    n_in, n_out = _dims(inp)[-1], _dims(out)[-1]
    if n_in is not None and n_in != len(observation_names):
        raise ConfigError(
            f"{source}: takes {n_in} observations; {character}'s --observations are "
            f"{_listing('names', observation_names)} (pass the names it was trained on, "
            "in order, with --observations)"
        )
    if n_out is not None and n_out != len(joint_names):
        raise ConfigError(
            f"{source}: gives {n_out} actions; {character} has "
            f"{_listing('joints', joint_names)} (one normalized action each, in this order)"
        )


def wrap_model(
    model: onnx.ModelProto,
    source: str,
    metadata: dict[str, str],
    center: np.ndarray,
    half_range: np.ndarray,
) -> onnx.ModelProto:
    """The wrapped model (module docstring); ``metadata``: the keys of
    onnx_policy.METADATA_KEYS (and optional ones) as strings."""
    inp, out = _io(model, source)
    n_obs = len(json.loads(metadata["observation_names"]))
    n_joints = len(center)
    wrapped = onnx.ModelProto()
    wrapped.CopyFrom(model)
    graph = wrapped.graph
    taken = {v.name for v in (*graph.input, *graph.output, *graph.value_info)}
    taken |= {name for node in graph.node for name in (*node.input, *node.output)}
    if {"observation", "targets"} & taken:
        raise ConfigError(
            f"{source}: the graph already names a tensor 'observation' or 'targets'; rename "
            "it (the wrapped policy's input and output are named so)"
        )
    prefix = "sim2real_wrap_"
    source_input = next(v for v in graph.input if v.name == inp.name)
    graph.input.remove(source_input)
    graph.input.insert(
        0, helper.make_tensor_value_info("observation", TensorProto.DOUBLE, [1, n_obs])
    )
    in_shape = [n_obs] if len(_dims(inp)) == 1 else [1, n_obs]
    head = [
        helper.make_node(
            "Cast", ["observation"], [prefix + "cast"], to=inp.type.tensor_type.elem_type
        ),
        helper.make_node("Reshape", [prefix + "cast", prefix + "in_shape"], [inp.name]),
    ]
    tail = [
        helper.make_node("Cast", [out.name], [prefix + "action"], to=TensorProto.DOUBLE),
        helper.make_node("Reshape", [prefix + "action", prefix + "out_shape"], [prefix + "row"]),
        helper.make_node("Clip", [prefix + "row", prefix + "low", prefix + "high"], [prefix + "a"]),
        helper.make_node("Mul", [prefix + "a", prefix + "half_range"], [prefix + "scaled"]),
        helper.make_node("Add", [prefix + "scaled", prefix + "center"], ["targets"]),
    ]
    constants = {
        "in_shape": np.array(in_shape, dtype=np.int64),
        "out_shape": np.array([1, n_joints], dtype=np.int64),
        "low": np.array(-1.0),
        "high": np.array(1.0),
        "half_range": np.asarray(half_range, dtype=np.float64).reshape(1, n_joints),
        "center": np.asarray(center, dtype=np.float64).reshape(1, n_joints),
    }
    graph.initializer.extend(numpy_helper.from_array(v, prefix + k) for k, v in constants.items())
    nodes = [*head, *graph.node, *tail]
    del graph.node[:]
    graph.node.extend(nodes)
    del graph.output[:]
    graph.output.append(helper.make_tensor_value_info("targets", TensorProto.DOUBLE, [1, n_joints]))
    keep = [p for p in wrapped.metadata_props if p.key not in metadata]
    del wrapped.metadata_props[:]
    wrapped.metadata_props.extend(keep)
    for key, value in {"schema_version": str(SCHEMA_VERSION), **metadata}.items():
        entry = wrapped.metadata_props.add()
        entry.key, entry.value = key, value
    try:
        onnx.checker.check_model(wrapped)
    except onnx.checker.ValidationError as exc:
        raise ConfigError(f"{source}: the wrapped graph is not valid ONNX: {exc}") from exc
    return wrapped


def verify_wrapped(
    source: onnx.ModelProto,
    wrapped: onnx.ModelProto,
    where: str,
    observation_names: tuple[str, ...],
    joint_names: tuple[str, ...],
    center: np.ndarray,
    half_range: np.ndarray,
) -> float:
    """Max |wrapped - (center + half_range * clip(source))| [rad] over 100 observations
    drawn from a fixed seed; a graph that fails to run on them is refused (ConfigError)
    with the observation and joint names listed."""
    import onnxruntime as ort

    def session(model: onnx.ModelProto):
        return ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])

    inp, _ = _io(source, where)
    raw, ours = session(source), session(wrapped)
    dtype = helper.tensor_dtype_to_np_dtype(inp.type.tensor_type.elem_type)
    rng = np.random.default_rng(0)
    worst = 0.0
    for obs in rng.uniform(-2.0, 2.0, (100, len(observation_names))):
        feed = obs.astype(dtype) if len(_dims(inp)) == 1 else obs[None].astype(dtype)
        try:
            action = np.asarray(raw.run(None, {inp.name: feed})[0], dtype=np.float64)
            targets = ours.run(None, {"observation": obs[None]})[0]
        except Exception as exc:  # onnxruntime raises its own exception types
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise ConfigError(
                f"{where}: does not run on {_listing('observations', observation_names)} "
                f"giving {_listing('actions (joints)', joint_names)}: {first}"
            ) from exc
        if action.size != len(joint_names):
            raise ConfigError(
                f"{where}: gives {action.size} actions; the character has "
                f"{_listing('joints', joint_names)}"
            )
        expected = center + half_range * np.clip(action.reshape(-1), -1.0, 1.0)
        worst = max(worst, float(np.max(np.abs(targets.reshape(-1) - expected))))
    return worst
