"""anneal --anneal-frequency: the FDC's frequency becomes one more annealed parameter, and
the policy it writes runs on the task as it is (which keeps the frequency fixed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sim2real.characters import character_dir
from sim2real.cli import main
from sim2real.errors import ConfigError, PolicyMismatchError
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import load_character, load_policy_character, policy_params
from sim2real.sim.evaluate import evaluate_policy

SHIPPED = character_dir("spider") / "policy.json"


@pytest.fixture(scope="module")
def retimed(tmp_path_factory) -> Path:
    """A 6-iteration fine-tune of the shipped gait with its frequency annealed."""
    out = tmp_path_factory.mktemp("retimed") / "run"
    args = ["anneal", "spider", "--init", str(SHIPPED), "--anneal-frequency", "--seed", "3"]
    args += ["--iterations", "6", "--episode-seconds", "1", "--t-initial", "0.5", "--moves", "16"]
    assert main([*args, "--threads", "1", "--quiet", "--out", str(out)]) == 0
    return out / "policy.json"


def test_the_frequency_is_annealed_from_the_policy_s(retimed: Path) -> None:
    policy = load_policy(retimed)
    assert policy.hyperparameters["anneal_frequency"] is True
    assert policy.provenance["anneal_frequency"] is True
    character = load_policy_character(policy)
    params = policy_params(character, policy, retimed)
    assert len(params) == len(load_character("spider").controller.space.names) + 1
    assert 0.5 <= policy.params["frequency_hz"] <= 3.0  # the task's frequency_range_hz
    # the task keeps its frequency fixed: the plain character refuses the policy, by name
    with pytest.raises(PolicyMismatchError, match="anneal_frequency"):
        policy_params(load_character("spider"), policy, retimed)


def test_evaluate_and_export_run_the_retimed_policy_at_its_frequency(
    retimed: Path, tmp_path: Path
) -> None:
    policy = load_policy(retimed)
    evaluation = evaluate_policy(retimed, "flat", 1, 1000, 1.0, 1).summary()
    assert np.isfinite(evaluation["distance_mean_m"])
    onnx_file = tmp_path / "retimed.onnx"
    assert main(["export", str(retimed), "-o", str(onnx_file)]) == 0
    from sim2real.policy.onnx_policy import OnnxPolicy

    onnx_policy = OnnxPolicy(onnx_file)
    character = load_policy_character(policy)
    params = policy_params(character, policy, retimed)
    t = np.array([0.37])
    want = character.controller.targets(params[None], np.zeros((1, 0)), t)[0]
    assert np.allclose(onnx_policy.targets(float(t[0])), want, atol=1e-9)


def test_init_from_a_retimed_policy_needs_the_flag(retimed: Path, tmp_path: Path, capsys) -> None:
    """A policy whose frequency moved off the task's cannot seed a fixed-frequency run."""
    data = json.loads(retimed.read_text())
    data["params"]["frequency_hz"] = 1.7
    moved = tmp_path / "moved.json"
    moved.write_text(json.dumps(data))
    args = ["anneal", "spider", "--init", str(moved), "--iterations", "1", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "never")]) == 2
    assert "--anneal-frequency" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()


def test_a_controller_without_the_setting_is_refused() -> None:
    with pytest.raises(ConfigError, match="no setting anneal_frequency"):
        load_character("cyclist", controller_overrides={"anneal_frequency": True})
    data = json.loads(SHIPPED.read_text())
    assert data["controller"]["hyperparameters"]["anneal_frequency"] is False  # unchanged
