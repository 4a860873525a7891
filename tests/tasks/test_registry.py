"""The task registry: [fitness] type -> task; tasks/base.py imports no task of its own."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import sim2real.tasks.base
from sim2real.config import FitnessConfig
from sim2real.errors import ConfigError
from sim2real.tasks import make_task
from sim2real.tasks.base import ModelIndex
from sim2real.tasks.registry import TASKS
from sim2real.tasks.ride import CyclistTask, SnowboarderTask
from sim2real.tasks.spider import SpiderTask

INDEX = ModelIndex(root_qpos_adr=0, root_qvel_adr=0, body_ids={"head": 2, "pelvis": 3})


@pytest.mark.parametrize(
    ("name", "cls", "observations"),
    [
        ("spider", SpiderTask, ()),
        ("walk", SpiderTask, ()),
        ("cyclist", CyclistTask, ("lean", "speed")),
        ("snowboarder", SnowboarderTask, ("edge",)),
    ],
)
def test_each_fitness_type_makes_its_task(name: str, cls: type, observations: tuple) -> None:
    task = make_task(FitnessConfig(name), observations, INDEX, "task.toml")
    assert type(task) is cls and task.observation_names == observations
    assert name in TASKS


def test_an_unknown_fitness_type_names_the_file_and_the_valid_ones() -> None:
    with pytest.raises(ConfigError) as info:
        make_task(FitnessConfig("swim"), (), INDEX, "models/x/task.toml")
    assert str(info.value) == (
        "models/x/task.toml: [fitness] type: unknown fitness type 'swim'; "
        "valid types: spider, walk, cyclist, snowboarder"
    )


def test_base_imports_no_task_module() -> None:
    tree = ast.parse(Path(sim2real.tasks.base.__file__).read_text())
    imported = {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert not {m for m in imported if m and m.startswith("sim2real.tasks")}
