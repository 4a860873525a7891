"""N episodes of one character in a ``mujoco.batch``, stepped one control step at a time.

The engine under ``Sim2RealEnv`` (one simulation) and ``Sim2RealVectorEnv`` (many). It
does what ``EpisodeRunner`` (sim/rollout.py) does in closed loop, step for step, with
the actions coming from outside:

- reset: the home keyframe, joint noise, a start offset (sim/start.py), and, with
  ``[randomize]`` copies, each simulation's copy (sim/randomize.py);
- step: normalized actions a in [-1, 1] become PD targets ``center + half_range * a``
  [rad] (the joint ranges, in joint order: the MLP controller's own formula), held for
  ``n_substeps`` physics steps;
- reward: the difference of the task's running score. After k control steps the task
  scores the root trajectory so far (``Task.score``, the very fitness ``evaluate``
  reports, effort included), and the reward of step k is that score less the score
  after step k - 1 (0 before the first step). An episode's return telescopes to the
  task's fitness of the whole episode;
- terminated: the task says it fell (``Task.fallen``) or the simulation diverged
  (its reward then brings the return to the task's DIVERGED_FITNESS);
- truncated: the episode reached its length (the task's ``episode_seconds``).

Effort (the load of every physics step) is measured only when the task's fitness
charges for it (``[fitness] effort_penalty`` > 0): then each physics step is a call of
its own; otherwise one call steps all the substeps.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from sim2real.sim.character import Character
from sim2real.sim.observations import NamedObservations
from sim2real.sim.randomize import Variants, randomized_fields
from sim2real.sim.start import StartOffsets, apply_start
from sim2real.tasks.base import DIVERGED_FITNESS, RootTrajectory, SimState

_DIVERGENCE_WARNINGS = [
    int(w)
    for w in (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADQVEL,
    )
]


@dataclass(frozen=True)
class StepResult:
    """What one control step of every simulation gives, each (N, ...)."""

    observation: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    score: np.ndarray
    diverged: np.ndarray


class BatchEpisodes:
    """``n`` simulations of ``character``, each in an episode of its own.

    Args:
        character: scene, task and servo model (sim/character.py ``load_character``).
        n: simulations.
        threads: mujoco.batch worker threads (0: all CPUs); results do not depend on it.
        observations: observation names (sim/observations.py); None: the default.
        seconds: episode length [s]; None: the task's ``episode_seconds``.
        variants: randomized copies, chosen per reset; None: the nominal model.
        running_score: score every episode's trajectory so far at every step (the
            rewards); False: the step's reward and score are 0 (a caller that makes its
            own rewards, rl/rollouts.py, skips that O(steps) work).
    """

    def __init__(
        self,
        character: Character,
        n: int,
        threads: int = 0,
        observations: tuple[str, ...] | None = None,
        seconds: float | None = None,
        variants: Variants | None = None,
        running_score: bool = True,
    ) -> None:
        self.character, self.n = character, n
        self.running_score = running_score
        scene, cfg = character.scene, character.config
        self.scene, self.task = scene, character.task
        self.observations = NamedObservations(character, observations)
        self.n_substeps = cfg.n_substeps
        self.control_dt = cfg.control_dt
        self.length = max(1, round((seconds or cfg.episode_seconds) / cfg.control_dt))
        self.batch = mj_batch.Batch(scene.model, n, threads)
        self._qpos, self._qvel = self.batch.bind("qpos"), self.batch.bind("qvel")
        self._xpos, self._ctrl = self.batch.bind("xpos"), self.batch.bind("ctrl")
        self._sensordata = self.batch.bind("sensordata")
        self._force = self.batch.bind("actuator_force")
        lo, hi = scene.joint_range[:, 0], scene.joint_range[:, 1]
        self.center, self.half_range = (lo + hi) / 2.0, 0.5 * (hi - lo)
        limit = np.abs(scene.model.actuator_forcerange[:, 1]).astype(float)
        limited = scene.model.actuator_forcelimited.astype(bool) & (limit > 0)
        self._inv_range = np.where(limited, 1.0 / np.where(limited, limit, 1.0), 0.0)
        self.measure_effort = cfg.fitness.effort_penalty != 0.0
        self.variants = variants
        nu = scene.model.nu
        self.trajectory = np.zeros((n, self.length + 1, 7))
        self.k = np.zeros(n, dtype=int)  # control steps each episode has run
        self.load2 = np.zeros((n, nu))
        self.previous = np.zeros(n)  # the running score after the last step
        self.copy = np.zeros(n, dtype=int)

    # --- reset ---------------------------------------------------------------------

    def targets(self, actions: np.ndarray) -> np.ndarray:
        """(N, J) PD targets [rad] of (N, J) normalized actions (clipped to [-1, 1]).

        Raises:
            ValueError: an action is NaN or infinite (MuJoCo would zero it silently and
                the return would be wrong), naming the joints.
        """
        actions = np.asarray(actions, dtype=np.float64)
        bad = ~np.isfinite(actions)
        if bad.any():
            columns = np.flatnonzero(bad.any(axis=0)) if bad.ndim > 1 else np.flatnonzero(bad)
            names = ", ".join(self.scene.joint_names[c] for c in columns)
            raise ValueError(f"non-finite action for joint(s) {names}")
        return self.center + self.half_range * np.clip(actions, -1.0, 1.0)

    def reset(
        self,
        ids: np.ndarray,
        joint_noise: np.ndarray | None = None,
        start: StartOffsets | None = None,
        copies: np.ndarray | None = None,
    ) -> np.ndarray:
        """Start new episodes in simulations ``ids``; their (len(ids), n_obs) observations.

        Args:
            joint_noise: (len(ids), J) offsets [rad] added to the home pose (clipped to
                the joint ranges), as ``evaluate`` draws them.
            start: per-episode turn, lean and speed (sim/start.py).
            copies: the randomized copy each simulation runs on (with ``variants``).
        """
        ids = np.asarray(ids, dtype=int)
        if self.variants is not None and copies is not None:
            fields = randomized_fields(self.scene.model, self.variants, np.asarray(copies))
            for name, values in fields.items():
                self.batch.expand(name)[ids] = values
            self.batch.set_const(ids)
            self.copy[ids] = copies
        scene = self.scene
        self.batch.reset(ids, keyframe=scene.home_key_id, stage=mujoco.mjtStage.mjSTAGE_NONE)
        qpos, qvel = self._qpos[ids], self._qvel[ids]
        if joint_noise is not None:
            adr = scene.joint_qpos_adr
            qpos[:, adr] = np.clip(
                qpos[:, adr] + joint_noise, scene.joint_range[:, 0], scene.joint_range[:, 1]
            )
        if start is not None:
            apply_start(qpos, qvel, scene.root_qpos_adr, scene.root_qvel_adr, start)
        self._qpos[ids], self._qvel[ids] = qpos, qvel
        self.batch.forward(ids)
        root = scene.root_qpos_adr
        self.trajectory[ids, 0] = self._qpos[ids, root : root + 7]
        self.k[ids], self.load2[ids], self.previous[ids] = 0, 0.0, 0.0
        return self.observe(ids)

    def observe(self, ids: np.ndarray | None = None) -> np.ndarray:
        """(len(ids), n_obs) observations of simulations ``ids`` (None: all)."""
        return self.observations.observe(self.state(ids))

    def state(self, ids: np.ndarray | None = None) -> SimState:
        """The simulations' state (``ids``; None: all), to observe other names with."""
        rows = slice(None) if ids is None else ids
        return SimState(
            self._qpos[rows], self._qvel[rows], self._xpos[rows], self._sensordata[rows]
        )

    # --- step ----------------------------------------------------------------------

    def step(self, actions: np.ndarray) -> StepResult:
        """One control step of every simulation from (N, J) normalized actions."""
        self._ctrl[:] = self.targets(np.asarray(actions, dtype=np.float64).reshape(self.n, -1))
        diverged = np.zeros(self.n, dtype=bool)
        try:
            if self.measure_effort:
                for _ in range(self.n_substeps):
                    self.batch.step()
                    load = self._force * self._inv_range
                    self.load2 += load * load / self.n_substeps
            else:
                self.batch.step(nstep=self.n_substeps)
        except mj_batch.SimulationError as exc:
            diverged[np.asarray(exc.ids, dtype=int)] = True
        counts = self.batch.warning[:, _DIVERGENCE_WARNINGS, 0]
        diverged |= np.any(counts > 0, axis=1) | ~np.all(np.isfinite(self._qpos), axis=1)
        # an ended episode steps on (its last row overwritten) until it is reset
        self.k = np.minimum(self.k + 1, self.length)
        root = self.scene.root_qpos_adr
        self.trajectory[np.arange(self.n), self.k] = self._qpos[:, root : root + 7]
        state = SimState(self._qpos, self._qvel, self._xpos, self._sensordata)
        fallen = self.task.fallen(state) & ~diverged
        observation = self.observations.observe(state)
        score = self._running_score(diverged, fallen) if self.running_score else np.zeros(self.n)
        reward = score - self.previous
        self.previous = score
        terminated = fallen | diverged
        truncated = (self.k >= self.length) & ~terminated
        return StepResult(observation, reward, terminated, truncated, score, diverged)

    def _running_score(self, diverged: np.ndarray, fallen: np.ndarray) -> np.ndarray:
        """The task's fitness of each episode's trajectory so far, in one ``Task.score``
        call: an episode shorter than the longest repeats its last state to fill the
        batch, as ``EpisodeRunner`` holds a fallen episode's root where it fell (a task's
        score does not change when its trajectory's last state repeats)."""
        longest = int(self.k.max())
        upto = np.minimum(np.arange(longest + 1)[None, :], self.k[:, None])
        path = self.trajectory[np.arange(self.n)[:, None], upto]
        effort = self.load2 / np.maximum(self.k, 1)[:, None] if self.measure_effort else None
        trajectory = RootTrajectory(pos=path[..., :3], quat=path[..., 3:7])
        score = self.task.score(trajectory, diverged, fallen, effort).fitness
        return np.where(diverged, DIVERGED_FITNESS, score)

    def get_data(self, sim: int) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Simulation ``sim``'s model and its data, kinematics computed (to render it)."""
        model = self.batch.get_model(sim)
        data = self.batch.get_data(sim)
        mujoco.mj_forward(model, data)
        return model, data
