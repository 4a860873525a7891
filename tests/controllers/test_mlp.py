"""The MLP controller: shapes, bounded outputs, batching, JSON, and its ONNX export."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sim2real.controllers.mlp import MLPController
from sim2real.errors import PolicyMismatchError
from sim2real.policy import onnx_export
from sim2real.policy.onnx_policy import OnnxPolicy
from sim2real.policy.policy_file import PolicyFile, load_policy, save_policy

JOINTS = ("left_elbow", "right_elbow")
RANGE = np.array([[-0.3, 1.2], [-0.3, 1.2]])


def make(hidden=(4,)) -> MLPController:
    return MLPController(JOINTS, RANGE, ("lean", "speed"), hidden=hidden)


def test_network_shape_of_the_paper_cyclist() -> None:
    mlp = make()
    assert mlp.shapes == [(4, 2), (2, 4)]  # 2 inputs -> 4 hidden -> 2 outputs
    assert mlp.space.size == 4 * 2 + 4 + 2 * 4 + 2
    assert set(mlp.space.groups) == {"weight", "bias"}
    assert make(hidden=(8, 6)).shapes == [(8, 2), (6, 8), (2, 6)]


def test_outputs_stay_inside_the_joint_ranges_and_batch() -> None:
    mlp = make()
    rng = np.random.default_rng(0)
    params = np.stack([rng.uniform(-4, 4, mlp.space.size) for _ in range(5)])
    obs = rng.uniform(-50, 50, size=(5, 2))
    out = mlp.targets(params, obs, None)
    assert out.shape == (5, 2)
    assert np.all(out >= RANGE[:, 0]) and np.all(out <= RANGE[:, 1])
    for b in range(5):
        assert np.allclose(mlp.targets(params[b : b + 1], obs[b : b + 1], None)[0], out[b])


def test_zero_network_outputs_the_range_centre() -> None:
    mlp = make()
    out = mlp.targets(np.zeros((1, mlp.space.size)), np.array([[0.3, 2.0]]), None)
    assert np.allclose(out, RANGE.mean(axis=1))


def test_json_round_trip_and_bad_shapes() -> None:
    mlp = make()
    params = mlp.initial_params(np.random.default_rng(1))
    assert np.array_equal(mlp.params_from_json(mlp.params_to_json(params)), params)
    bad = mlp.params_to_json(params)
    bad["layers"][0]["bias"] = [0.0]
    with pytest.raises(PolicyMismatchError, match="malformed"):
        mlp.params_from_json(bad)


def test_onnx_export_agrees_with_numpy(tmp_path: Path) -> None:
    mlp = make(hidden=(4, 3))
    params = mlp.initial_params(np.random.default_rng(2)) * 4
    policy = PolicyFile(
        character="cyclist",
        model_file="cyclist.xml",
        model_sha256="0" * 64,
        controller_type="mlp",
        hyperparameters=mlp.hyperparameters(),
        joint_names=JOINTS,
        control_dt=0.02,
        params=mlp.params_to_json(params),
        provenance={"command": "test"},
    )
    path = tmp_path / "p.json"
    save_policy(policy, path)
    out, error = onnx_export.export_policy(path, tmp_path / "p.onnx")
    assert error <= 1e-9
    runner = OnnxPolicy(out)
    assert not runner.time_input and runner.observation_names == ("lean", "speed")
    obs = np.array([0.1, 3.0])
    expected = mlp.targets(params[None], obs[None], None)[0]
    assert np.allclose(runner.targets(0.0, obs), expected, atol=1e-12)
    meta = json.loads(runner.metadata["observation_names"])
    assert meta == ["lean", "speed"]
    assert load_policy(path).controller_type == "mlp"
