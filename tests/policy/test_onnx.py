"""ONNX export: the graph agrees with the numpy FDC, carries its metadata, refuses to lie."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import onnx
import pytest

from sim2real.cli import main
from sim2real.errors import PolicyMismatchError
from sim2real.policy import onnx_export
from sim2real.policy.controller import controller_from_policy
from sim2real.policy.onnx_policy import OnnxPolicy
from sim2real.policy.policy_file import load_policy, save_policy
from sim2real.sim.character import make_policy

SHIPPED = Path("models/spider/policy.json")


@pytest.fixture()
def exported(tmp_path: Path) -> Path:
    out = tmp_path / "spider.onnx"
    assert main(["export", str(SHIPPED), "-o", str(out)]) == 0
    return out


def test_metadata_has_exactly_the_keys(exported: Path) -> None:
    meta = {p.key: p.value for p in onnx.load(str(exported)).metadata_props}
    assert tuple(meta) == onnx_export.METADATA_KEYS
    assert meta["character"] == "spider" and float(meta["control_dt"]) == 0.02
    assert json.loads(meta["joint_names"])[:2] == ["L1_yaw", "L1_pitch"]
    assert json.loads(meta["observation_names"]) == []
    policy = load_policy(SHIPPED)
    assert meta["model_sha256"] == policy.model_sha256
    import hashlib

    assert meta["policy_sha256"] == hashlib.sha256(SHIPPED.read_bytes()).hexdigest()


def test_onnx_agrees_with_numpy_and_starts_at_t0(exported: Path) -> None:
    runner = OnnxPolicy(exported)
    controller, params = controller_from_policy(load_policy(SHIPPED))
    times = np.linspace(0.0, 30.0, 301)
    expected = controller.trajectory(params[None], times)[0]
    got = np.stack([runner.targets(t) for t in times])
    assert np.max(np.abs(got - expected)) <= 1e-9
    assert np.allclose(runner.start_targets(), expected[0])
    assert runner.joint_names == tuple(load_policy(SHIPPED).joint_names)


@pytest.mark.parametrize("anneal_frequency", [False, True])
def test_random_fdc_policies_export_exactly(spider, tmp_path: Path, anneal_frequency) -> None:
    import dataclasses

    from sim2real.controllers.fdc import FrequencyDomainController

    ctl = spider.controller
    fdc = FrequencyDomainController(ctl.joint_names, ctl.joint_range, 3, 1.2, anneal_frequency)
    character = dataclasses.replace(spider, controller=fdc)
    params = fdc.initial_params(np.random.default_rng(3))
    params[: len(ctl.joint_names)] = np.random.default_rng(4).uniform(-0.4, 0.4, 16)
    path = tmp_path / "p.json"
    save_policy(make_policy(character, params, {"command": "test"}), path)
    model = onnx_export.policy_to_onnx(load_policy(path), "0" * 64)
    assert onnx_export.verify(model, load_policy(path), seconds=10.0) <= 1e-9


def test_export_refuses_to_write_when_onnx_disagrees(monkeypatch, tmp_path: Path, capsys) -> None:
    monkeypatch.setattr(onnx_export, "verify", lambda model, policy, seconds=20.0: 3e-4)
    out = tmp_path / "bad.onnx"
    assert main(["export", str(SHIPPED), "-o", str(out)]) == 1
    assert not out.exists()
    assert "not written" in capsys.readouterr().err


def test_export_refuses_to_overwrite(exported: Path) -> None:
    assert main(["export", str(SHIPPED), "-o", str(exported)]) == 2


def test_onnx_without_metadata_is_refused(tmp_path: Path, exported: Path) -> None:
    model = onnx.load(str(exported))
    del model.metadata_props[:]
    bare = tmp_path / "bare.onnx"
    onnx.save(model, str(bare))
    with pytest.raises(PolicyMismatchError, match="metadata lacks"):
        OnnxPolicy(bare)
