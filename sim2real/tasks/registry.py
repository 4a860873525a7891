"""The tasks, by ``[fitness] type``: the one place a task name is looked up."""

from __future__ import annotations

from collections.abc import Callable, Mapping

from sim2real.config import FitnessConfig
from sim2real.errors import ConfigError
from sim2real.tasks.base import ModelIndex, Task
from sim2real.tasks.ride import CyclistTask, SnowboarderTask
from sim2real.tasks.spider import SpiderTask

#: (the [fitness] table, observation names, model index, the task.toml for errors) -> task
TaskFactory = Callable[[FitnessConfig, tuple[str, ...], ModelIndex, str], Task]

#: every task, by its ``[fitness] type`` name; "walk" is the spider's score under a name
#: that fits any legged walker
TASKS: Mapping[str, TaskFactory] = {
    "spider": SpiderTask,
    "walk": SpiderTask,
    "cyclist": CyclistTask,
    "snowboarder": SnowboarderTask,
}


def make_task(
    fitness: FitnessConfig, observations: tuple[str, ...], index: ModelIndex, where: str = ""
) -> Task:
    """The task named by ``[fitness] type``, observing ``observations`` (task.toml names).

    Args:
        where: the task.toml, named in errors.
    """
    if fitness.type not in TASKS:
        raise ConfigError(
            f"{where}: [fitness] type: unknown fitness type {fitness.type!r}; "
            f"valid types: {', '.join(TASKS)}"
        )
    return TASKS[fitness.type](fitness, observations, index, where)
