"""The task.toml schema: validated sections; [controller] kept unread for its controller."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim2real.characters import character_dir
from sim2real.config import load_task
from sim2real.errors import ConfigError


def test_the_controller_section_is_kept_unread_with_its_file() -> None:
    task = load_task(character_dir("cyclist"))
    assert task.controller.path == character_dir("cyclist") / "task.toml"
    assert task.controller.name == "controller"
    assert task.controller.data["type"] == "mlp"
    assert task.controller.data["observations"] == ["lean", "lean_rate", "speed"]


def test_a_task_without_a_controller_section_is_refused(spider_copy: Path) -> None:
    toml = spider_copy / "task.toml"
    toml.write_text(toml.read_text().replace("[controller]", "[controler]"))
    with pytest.raises(ConfigError) as info:
        load_task(spider_copy)
    assert str(info.value) == f"{toml}: missing table [controller]"


def test_effort_penalty_defaults_to_off_and_is_checked(spider_copy: Path) -> None:
    assert load_task(spider_copy).fitness.effort_penalty == 0.0
    toml = spider_copy / "task.toml"
    text = toml.read_text()
    toml.write_text(text.replace("effort_penalty = 0.0", "effort_penalty = 1.5"))
    assert load_task(spider_copy).fitness.effort_penalty == 1.5
    for bad in ("-1.0", "nan", "inf", '"high"'):
        toml.write_text(text.replace("effort_penalty = 0.0", f"effort_penalty = {bad}"))
        with pytest.raises(ConfigError, match=r"fitness\W+effort_penalty"):
            load_task(spider_copy)


def test_fall_penalty_defaults_to_off_and_is_checked(spider_copy: Path) -> None:
    assert load_task(spider_copy).fitness.fall_penalty == 0.0
    toml = spider_copy / "task.toml"
    text = toml.read_text()
    toml.write_text(text.replace("effort_penalty = 0.0", "effort_penalty = 0.0\nfall_penalty = 15"))
    assert load_task(spider_copy).fitness.fall_penalty == 15.0
    toml.write_text(text.replace("effort_penalty = 0.0", "effort_penalty = 0.0\nfall_penalty = -2"))
    with pytest.raises(ConfigError, match=r"fitness\W+fall_penalty"):
        load_task(spider_copy)
