"""What every task shares: the root trajectory it scores and the score it returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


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
        effort: the hottest servo's mean squared load over the episode (load = actuator
            force / its force range, the servo model's stall torque; copper loss goes as
            its square); zeros where the runner did not measure it.
    """

    fitness: np.ndarray
    distance: np.ndarray
    lateral: np.ndarray
    fell: np.ndarray
    diverged: np.ndarray
    effort: np.ndarray | None = None


#: the fitness of a diverged simulation: below anything a real episode scores
DIVERGED_FITNESS = -1.0e6


@dataclass(frozen=True)
class SimState:
    """The state of B simulations at one control step, as plain arrays.

    Attributes:
        qpos: (B, nq) generalized positions (free joints: position [m], quaternion w x y z).
        qvel: (B, nv) generalized velocities (free joints: world linear [m/s], then local
            angular [rad/s]).
        xpos: (B, nbody, 3) world body positions [m].
        sensordata: (B, nsensordata) the model's sensor readings (units per sensor, e.g. a
            rangefinder's distance [m]), computed at the start of the last physics step;
            None where the caller has none to give.
    """

    qpos: np.ndarray
    qvel: np.ndarray
    xpos: np.ndarray
    sensordata: np.ndarray | None = None

    @classmethod
    def of_data(cls, data: Any) -> SimState:
        """The state of one MjData, as a batch of one."""
        return cls(data.qpos[None], data.qvel[None], data.xpos[None], data.sensordata[None])

    def take(self, rows: np.ndarray) -> SimState:
        """The state of simulations ``rows`` (a boolean mask or indices)."""
        sensors = None if self.sensordata is None else self.sensordata[rows]
        return SimState(self.qpos[rows], self.qvel[rows], self.xpos[rows], sensors)


@dataclass(frozen=True)
class ModelIndex:
    """What a task needs to know of the model: body ids, the root joint's addresses, the
    qpos and qvel addresses of each named hinge or slide joint (``joint_adr``) and the
    sensordata address of each named one-value sensor (``sensor_adr``)."""

    root_qpos_adr: int
    root_qvel_adr: int
    body_ids: dict[str, int] = field(default_factory=dict)
    joint_adr: dict[str, tuple[int, int]] = field(default_factory=dict)
    sensor_adr: dict[str, int] = field(default_factory=dict)


class Task(Protocol):
    """Observes and scores episodes; tasks see numpy arrays only, never MuJoCo."""

    #: the observation features, in order (empty for open-loop controllers)
    observation_names: tuple[str, ...]
    #: whether ``fallen`` can end an episode (then it is simulated step by step)
    ends_early: bool

    def observe(self, state: SimState) -> np.ndarray:
        """Observation (B, n_obs) for closed-loop controllers; (B, 0) for open loop."""
        ...

    def fallen(self, state: SimState) -> np.ndarray:
        """(B,) bool: the episode ends here (the character fell)."""
        ...

    def score(
        self,
        trajectory: RootTrajectory,
        diverged: np.ndarray,
        fallen: np.ndarray,
        effort: np.ndarray | None = None,
    ) -> EpisodeScore:
        """Fitness and metrics of B finished episodes; ``fallen`` marks those ended early;
        ``effort`` (B, nu) is each servo's mean squared load (``episode_effort``)."""
        ...


def episode_effort(load_squared_sum: np.ndarray, samples: np.ndarray | int) -> np.ndarray:
    """(B, nu) each servo's mean squared load: from (B, nu) sums of (force/range)² over
    ``samples`` control steps' worth of physics steps of each episode."""
    count = np.maximum(np.asarray(samples, dtype=float), 1.0)
    return np.asarray(load_squared_sum, dtype=float) / np.reshape(count, (-1, 1))


def effort_cost(config: Any, servo_effort: np.ndarray) -> np.ndarray:
    """(B,) fitness lost to effort: each servo's effort above ``effort_free`` costs
    ``effort_penalty`` per unit, ``W * sum_i max(0, e_i - E)`` (``config``: the task's
    FitnessConfig). Summed over the servos, not the hottest alone: a gait whose servos
    all run equally hot is pushed to cool every one of them, not left on a flat maximum."""
    excess = np.maximum(0.0, np.atleast_2d(servo_effort) - config.effort_free)
    return config.effort_penalty * excess.sum(axis=-1)


def no_effort(n: int, effort: np.ndarray | None) -> np.ndarray:
    """(n, nu) per-servo effort, zeros where it was not measured; a (n,) array is one
    column."""
    if effort is None:
        return np.zeros((n, 1))
    effort = np.asarray(effort, dtype=float)
    return effort.reshape(n, -1) if effort.size else np.zeros((n, 1))


def hottest(servo_effort: np.ndarray) -> np.ndarray:
    """(B,) the hottest servo's effort (what EpisodeScore.effort reports)."""
    return np.max(servo_effort, axis=-1)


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
