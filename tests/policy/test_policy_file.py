"""Policy files: exact round trip; other models and unknown schemas are refused clearly."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim2real.errors import ConfigError, PolicyMismatchError
from sim2real.policy.policy_file import SCHEMA_VERSION, load_policy, save_policy
from sim2real.sim.character import load_character, make_policy, policy_params

PROVENANCE = {
    "command": "sim2real anneal spider --seed 9",
    "seed": 9,
    "iterations": 12,
    "best_fitness": 0.5,
    "schedule": {"rate": 0.9998},
}


@pytest.fixture()
def saved(spider, tmp_path: Path) -> tuple[Path, np.ndarray]:
    params = spider.controller.initial_params(np.random.default_rng(9))
    path = tmp_path / "policy.json"
    save_policy(make_policy(spider, params, PROVENANCE), path)
    return path, params


def test_round_trip_is_exact(spider, saved) -> None:
    path, params = saved
    policy = load_policy(path)
    assert np.array_equal(policy_params(spider, policy, path), params)
    assert policy.character == "spider" and policy.schema_version == SCHEMA_VERSION
    assert policy.joint_names == spider.scene.joint_names
    assert policy.control_dt == spider.config.control_dt
    assert policy.controller_type == "fdc"
    assert policy.provenance["seed"] == 9 and "package_version" in policy.provenance
    assert policy.provenance["numerics"]["mujoco"] == mujoco.__version__
    assert len(policy.model_sha256) == 64


def test_file_records_what_the_issue_asks(saved) -> None:
    data = json.loads(saved[0].read_text())
    for key in (
        "schema_version",
        "character",
        "model_sha256",
        "controller",
        "joint_names",
        "control_dt",
        "params",
        "provenance",
    ):
        assert key in data
    assert set(data["controller"]) == {"type", "hyperparameters"}
    assert data["controller"]["hyperparameters"]["harmonics"] == 2


def test_unknown_schema_is_refused(saved) -> None:
    path, _ = saved
    data = json.loads(path.read_text())
    data["schema_version"] = 99
    path.write_text(json.dumps(data))
    with pytest.raises(PolicyMismatchError, match="schema_version 99"):
        load_policy(path)


def test_policy_of_another_model_is_refused(spider_copy: Path, saved) -> None:
    path, _ = saved
    xml = spider_copy / "spider.xml"
    xml.write_text(xml.read_text().replace('kp="5.16"', 'kp="6.0"'))
    other = load_character(spider_copy)
    with pytest.raises(PolicyMismatchError, match=r"another version of .*spider\.xml"):
        policy_params(other, load_policy(path), path)


def test_policy_of_another_character_is_refused(spider, saved) -> None:
    path, _ = saved
    data = json.loads(path.read_text())
    data["character"] = "cyclist"
    path.write_text(json.dumps(data))
    with pytest.raises(PolicyMismatchError, match="'cyclist', not 'spider'"):
        policy_params(spider, load_policy(path), path)


def test_not_json_is_a_config_error(tmp_path: Path) -> None:
    path = tmp_path / "broken.json"
    path.write_text("{ not json")
    with pytest.raises(ConfigError, match=r"broken\.json: not valid JSON"):
        load_policy(path)


def test_save_is_atomic_and_leaves_no_temp_files(spider, saved) -> None:
    path, params = saved
    save_policy(make_policy(spider, params, PROVENANCE), path)  # overwrite in place
    assert sorted(p.name for p in path.parent.iterdir()) == ["policy.json"]
