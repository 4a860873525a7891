"""Per-character tasks: observation, fitness and falls, parametrized by task.toml.

Tasks see plain numpy arrays (no MuJoCo), so they are cheap to test.
"""

from sim2real.tasks.base import EpisodeScore, RootTrajectory, Task
from sim2real.tasks.registry import make_task

__all__ = ["EpisodeScore", "RootTrajectory", "Task", "make_task"]
