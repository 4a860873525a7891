"""The task.toml schema: validated sections; [controller] kept unread for its controller."""

from __future__ import annotations

import re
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


@pytest.mark.parametrize("key", ["effort_penalty", "fall_penalty"])
def test_fitness_penalties_default_to_off_and_are_checked(spider_copy: Path, key: str) -> None:
    assert getattr(load_task(spider_copy).fitness, key) == 0.0
    toml = spider_copy / "task.toml"
    text = re.sub(r"(?m)^effort_penalty = 0\.0.*$", "", toml.read_text())  # the spider's 0

    def write(value: str) -> None:
        toml.write_text(text.replace("[fitness]\n", f"[fitness]\n{key} = {value}\n"))

    write("1.5")
    assert getattr(load_task(spider_copy).fitness, key) == 1.5
    for bad in ("-1.0", "nan", "inf", '"high"'):
        write(bad)
        with pytest.raises(ConfigError, match=rf"fitness\W+{key}"):
            load_task(spider_copy)
