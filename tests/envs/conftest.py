"""Fixtures of the env tests: a small MLP made with onnx.helper, as a trainer elsewhere
would export it (observations in, normalized actions out)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")


def make_mlp_onnx(path: Path, n_in: int, n_out: int, hidden: int = 8, seed: int = 0) -> Path:
    """A float32 tanh MLP, input ``obs`` (batch, n_in), output ``act`` (batch, n_out)."""
    import onnx
    from onnx import TensorProto, helper, numpy_helper

    rng = np.random.default_rng(seed)
    weights = {
        "w1": (rng.normal(size=(n_in, hidden)) * 0.3).astype(np.float32),
        "b1": np.zeros(hidden, np.float32),
        "w2": (rng.normal(size=(hidden, n_out)) * 0.3).astype(np.float32),
        "b2": np.zeros(n_out, np.float32),
    }
    nodes = [
        helper.make_node("Gemm", ["obs", "w1", "b1"], ["h"]),
        helper.make_node("Tanh", ["h"], ["ht"]),
        helper.make_node("Gemm", ["ht", "w2", "b2"], ["o"]),
        helper.make_node("Tanh", ["o"], ["act"]),
    ]
    graph = helper.make_graph(
        nodes,
        "mlp",
        [helper.make_tensor_value_info("obs", TensorProto.FLOAT, ["batch", n_in])],
        [helper.make_tensor_value_info("act", TensorProto.FLOAT, ["batch", n_out])],
        [numpy_helper.from_array(v, k) for k, v in weights.items()],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
    return path


@pytest.fixture()
def mlp_onnx(tmp_path: Path) -> Callable[[int, int], Path]:
    """``mlp_onnx(n_in, n_out)``: the path of a fresh MLP of those sizes."""
    return lambda n_in, n_out: make_mlp_onnx(tmp_path / f"mlp_{n_in}_{n_out}.onnx", n_in, n_out)
