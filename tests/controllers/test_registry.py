"""The controller registry: a [controller] type resolves to its config, controller and graph."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
from onnx import helper

from sim2real.characters import character_dir
from sim2real.cli import main
from sim2real.config import STEP_GROUPS, TomlTable, load_task
from sim2real.controllers import fdc, mlp
from sim2real.controllers.registry import (
    CONTROLLERS,
    controller_config,
    make_controller,
    onnx_graph,
    policy_settable,
    policy_settings,
    rebuild_controller,
)
from sim2real.errors import ConfigError, PolicyMismatchError

JOINTS = ("hip", "knee", "ankle")
RANGE = np.array([[-1.0, 1.0], [-0.5, 1.5], [-0.8, 0.3]])
SECTIONS = {
    "fdc": {"type": "fdc", "harmonics": 3, "frequency_hz": 1.5, "anneal_frequency": True},
    "mlp": {"type": "mlp", "observations": ["lean", "speed"], "observation_scale": [0.1, 5.0]},
}


def _run(graph, inputs: dict[str, np.ndarray]) -> np.ndarray:
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)])
    model.ir_version = 8
    session = ort.InferenceSession(model.SerializeToString(), providers=["CPUExecutionProvider"])
    return session.run(None, inputs)[0]


def test_the_table_lists_each_type_under_its_own_name() -> None:
    assert CONTROLLERS == {"fdc": fdc.CONTROLLER, "mlp": mlp.CONTROLLER}


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_a_type_resolves_from_config_to_controller_to_onnx_graph(kind: str) -> None:
    table = TomlTable(Path("task.toml"), "controller", SECTIONS[kind])
    config = controller_config(table)
    assert config.type == kind and table.data == SECTIONS[kind]  # the task's table stays unread
    controller = make_controller(config, JOINTS, RANGE)
    assert controller.type_name == kind and controller.joint_names == JOINTS
    params = controller.initial_params(np.random.default_rng(5)) * 2.0
    graph = onnx_graph(controller, params)
    if controller.open_loop:
        assert controller.observation_names == ()
        t = 0.37
        got = _run(graph, {"time": np.array([t])})
        expected = controller.targets(params[None], np.zeros((1, 0)), np.array([t]))[0]
    else:
        assert controller.observation_names == ("lean", "speed")
        obs = np.array([[0.05, 2.0]])
        got = _run(graph, {"observation": obs})
        expected = controller.targets(params[None], obs, np.zeros(1))[0]
    assert np.allclose(got, expected, atol=1e-12)
    rebuilt = rebuild_controller(kind, JOINTS, controller.hyperparameters())
    assert type(rebuilt) is type(controller)
    assert rebuilt.hyperparameters() == controller.hyperparameters()


def test_a_shipped_task_toml_resolves_its_controller() -> None:
    config = controller_config(load_task(character_dir("cyclist")).controller)
    assert isinstance(config, mlp.MlpConfig)
    assert config.observations == ("lean", "lean_rate", "speed") and config.hidden == (4,)
    spider = controller_config(load_task(character_dir("spider")).controller)
    assert isinstance(spider, fdc.FdcConfig)


def test_an_unknown_type_is_refused_with_the_valid_ones(spider_copy: Path, capsys) -> None:
    toml = spider_copy / "task.toml"
    toml.write_text(toml.read_text().replace('type = "fdc"', 'type = "pid"', 1))
    message = "unknown controller type 'pid'; valid types: fdc, mlp"
    with pytest.raises(ConfigError) as info:
        controller_config(load_task(spider_copy).controller)
    assert str(info.value) == message
    args = ["anneal", str(spider_copy), "--iterations", "2", "--episode-seconds", "0.2"]
    assert main([*args, "--out", str(spider_copy / "run")]) == 2
    assert capsys.readouterr().err.strip() == f"sim2real anneal: error: {message}"


def test_each_type_refuses_the_keys_of_another(tmp_path: Path) -> None:
    path = tmp_path / "task.toml"
    table = TomlTable(path, "controller", {"type": "fdc", "hidden": [4]})
    with pytest.raises(ConfigError) as info:
        controller_config(table)
    assert str(info.value) == f"{path}: [controller] has unknown key(s): hidden"
    table = TomlTable(path, "controller", {"type": "mlp", "hidden": [4]})
    with pytest.raises(ConfigError) as info:
        controller_config(table)
    assert str(info.value) == f"{path}: [controller] observations: expected a list of names"


def test_a_policy_of_an_unknown_type_cannot_be_rebuilt() -> None:
    with pytest.raises(PolicyMismatchError) as info:
        rebuild_controller("pid", JOINTS, {})
    assert str(info.value) == "cannot rebuild a 'pid' controller; known types: fdc, mlp"
    with pytest.raises(PolicyMismatchError, match="FDC hyper-parameters are incomplete"):
        rebuild_controller("fdc", JOINTS, {"harmonics": 2})


@pytest.mark.parametrize("kind", sorted(CONTROLLERS))
def test_every_parameter_group_has_an_anneal_step(kind: str) -> None:
    table = TomlTable(Path("task.toml"), "controller", SECTIONS[kind])
    controller = make_controller(controller_config(table), JOINTS, RANGE)
    assert set(controller.space.groups) <= set(STEP_GROUPS)


def test_a_policy_sets_its_own_inputs_and_layers_under_their_policy_file_keys() -> None:
    hyper = {
        "observation_names": ["edge", "L_knee"],
        "observation_scale": [0.1, 0.5],
        "hidden": [8],
        "weight_limit": 1.0,
    }
    assert policy_settable("mlp") == ("observation_names", "observation_scale", "hidden")
    assert policy_settings("mlp", hyper) == {  # config fields, lists as tuples
        "observations": ("edge", "L_knee"),
        "observation_scale": (0.1, 0.5),
        "hidden": (8,),
    }
    assert policy_settings("mlp", {"weight_limit": 1.0}) == {}
    assert policy_settings("nonesuch", hyper) == {}
