"""A policy of a character outside the bundled ones is found again from anywhere."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from sim2real.characters import character_dir
from sim2real.errors import ConfigError
from sim2real.policy.policy_file import load_policy, save_policy
from sim2real.sim.character import load_character, load_policy_character, make_policy
from sim2real.sim.evaluate import evaluate_policy


def _creature(tmp_path: Path) -> Path:
    """The hexapod copied into a model folder of its own, renamed ``creature``."""
    folder = tmp_path / "models_of_mine" / "creature"
    shutil.copytree(character_dir("hexapod"), folder)
    task = folder / "task.toml"
    task.write_text(task.read_text().replace('name = "hexapod"', 'name = "creature"'))
    return folder


def _policy_of(folder: Path, out: Path) -> Path:
    character = load_character(folder)
    params = character.controller.initial_params(np.random.default_rng(0))
    path = out / "policy.json"
    out.mkdir(parents=True, exist_ok=True)
    save_policy(make_policy(character, params, {"command": "test"}), path)
    return path


def test_a_policy_records_its_model_folder_and_runs_from_another_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = _creature(tmp_path)
    path = _policy_of(folder, tmp_path / "runs" / "creature")
    policy = load_policy(path)
    assert policy.provenance["model_dir"] == str(folder.resolve())
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # ./creature is not here
    assert load_policy_character(policy).name == "creature"
    evaluation = evaluate_policy(path, trials=1, seconds=0.2, threads=1)
    assert evaluation.summary()["trials"] == 1


def test_a_policy_whose_model_folder_is_gone_names_file_character_and_what_to_do(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = _creature(tmp_path)
    path = _policy_of(folder, tmp_path / "runs")
    shutil.rmtree(folder)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ConfigError) as caught:
        evaluate_policy(path, trials=1, seconds=0.2, threads=1)
    message = str(caught.value)
    assert str(path) in message and "'creature'" in message
    assert "gone" in message and "holds creature/" in message


def test_a_bundled_characters_policy_records_no_folder(tmp_path: Path) -> None:
    path = _policy_of(character_dir("hexapod"), tmp_path)
    assert "model_dir" not in load_policy(path).provenance
