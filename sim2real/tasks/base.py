"""What every task shares: the root trajectory it scores and the score it returns."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from sim2real.config import FitnessConfig
from sim2real.errors import ConfigError


@dataclass(frozen=True)
class RootTrajectory:
    """The root body's motion over B episodes, sampled at the control rate.

    Attributes:
        pos: (B, T + 1, 3) world position [m]; index 0 is the start.
        quat: (B, T + 1, 4) world orientation, w x y z.
    """

    pos: np.ndarray
    quat: np.ndarray


@dataclass(frozen=True)
class EpisodeScore:
    """Per-episode results, each of shape (B,).

    Attributes:
        fitness: what the annealer maximizes (worst for a diverged episode).
        distance: forward displacement along the start heading [m].
        lateral: sideways drift [m].
        fell: whether the episode counts as a fall (for the spider: it flipped over).
        diverged: whether the simulation went unstable.
    """

    fitness: np.ndarray
    distance: np.ndarray
    lateral: np.ndarray
    fell: np.ndarray
    diverged: np.ndarray


#: the fitness of a diverged simulation: below anything a real episode scores
DIVERGED_FITNESS = -1.0e6


class Task(Protocol):
    """Scores episodes from their root trajectories."""

    def observe(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """Observation (B, n_obs) for closed-loop controllers; (B, 0) for open loop."""
        ...

    def score(self, trajectory: RootTrajectory, diverged: np.ndarray) -> EpisodeScore:
        """Fitness and metrics of B finished episodes."""
        ...


def up_z(quat: np.ndarray) -> np.ndarray:
    """World z of the body's local z axis, from w x y z quaternions (..., 4)."""
    _, x, y, _ = np.moveaxis(quat, -1, 0)
    return 1.0 - 2.0 * (x * x + y * y)


def heading(quat: np.ndarray) -> np.ndarray:
    """Unit xy direction (..., 2) of the body's local x axis projected on the floor."""
    w, x, y, z = np.moveaxis(quat, -1, 0)
    hx = 1.0 - 2.0 * (y * y + z * z)
    hy = 2.0 * (x * y + w * z)
    norm = np.maximum(np.hypot(hx, hy), 1e-12)
    return np.stack([hx / norm, hy / norm], axis=-1)


def make_task(fitness: FitnessConfig) -> Task:
    """The task named by ``[fitness] type``."""
    from sim2real.tasks.spider import SpiderTask

    # "walk" is the spider's score under a name that fits any legged walker
    tasks = {"spider": SpiderTask, "walk": SpiderTask}
    if fitness.type not in tasks:
        raise ConfigError(f"unknown fitness type {fitness.type!r}; valid types: {', '.join(tasks)}")
    return tasks[fitness.type](fitness)
