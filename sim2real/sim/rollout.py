"""Batched episodes at the control rate, on all cores, with mujoco.batch.

B parameter vectors run as B simulations of one model. An open-loop controller
(the FDC) has its whole episode of targets computed up front and rolled out in
one ``Batch.rollout`` call; a closed-loop controller is stepped control step by
control step (``Batch.step(nstep=n_substeps)``), reading the state in between.
A simulation that diverges (MuJoCo's bad-qacc / bad-qpos / bad-qvel warnings, a
non-finite state, or a SimulationError) is flagged and scores worst; it never
raises. In closed loop, a simulation whose task says it fell (``Task.fallen``)
stops there: it is no longer stepped and its root stays where it fell.

Effort (``EpisodeScore.effort``): each actuator's force over its force range (the servo
model's stall torque) is squared and averaged over every physics step an episode ran,
in open and closed loop alike (sampling only the ends of control steps would miss the
torque peak right after each new target: the emulated servos heat by every step, and
an annealer learns to hide its peaks between samples); the hottest servo's mean is the
episode's effort.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from sim2real.controllers.base import Controller
from sim2real.sim.randomize import Variants, apply_variants
from sim2real.sim.scene import Scene
from sim2real.sim.start import StartOffsets, apply_start
from sim2real.tasks.base import EpisodeScore, RootTrajectory, SimState, Task, episode_effort

#: MuJoCo warnings that mean the simulation is no longer physical
_DIVERGENCE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
)


@dataclass(frozen=True)
class EpisodeBatch:
    """What ``EpisodeRunner.run`` returns: scores, the root trajectory and warnings.

    Attributes:
        warnings: (B,) total MuJoCo warning count of each simulation.
        steps: (B,) control steps each episode ran before it ended (fell, diverged or
            reached its length).
    """

    score: EpisodeScore
    trajectory: RootTrajectory
    warnings: np.ndarray
    steps: np.ndarray


class EpisodeRunner:
    """Runs up to ``n_sims`` episodes at once.

    Args:
        scene: the compiled scene.
        controller: a batched PD-target controller for the scene's joints.
        task: scores the episodes.
        control_dt: control period [s].
        n_substeps: physics steps per control step.
        n_sims: the most episodes one call runs.
        n_threads: worker threads (0: all CPUs). Results do not depend on it.
        closed_loop: force step-by-step simulation even for an open-loop controller.
    """

    def __init__(
        self,
        scene: Scene,
        controller: Controller,
        task: Task,
        control_dt: float,
        n_substeps: int,
        n_sims: int,
        n_threads: int = 0,
        closed_loop: bool = False,
    ) -> None:
        if tuple(controller.joint_names) != scene.joint_names:
            raise ValueError("controller joints differ from the scene's actuated joints")
        self.scene, self.controller, self.task = scene, controller, task
        self.control_dt, self.n_substeps = control_dt, n_substeps
        self.n_sims = n_sims
        self.closed_loop = closed_loop or not controller.open_loop or task.ends_early
        self.batch = mj_batch.Batch(scene.model, n_sims, n_threads)
        self._qpos = self.batch.bind("qpos")
        self._qvel = self.batch.bind("qvel")
        self._xpos = self.batch.bind("xpos")
        self._sensordata = self.batch.bind("sensordata")
        self._ctrl = self.batch.bind("ctrl")
        self._force = self.batch.bind("actuator_force")
        limit = np.abs(scene.model.actuator_forcerange[:, 1]).astype(float)
        limited = scene.model.actuator_forcelimited.astype(bool) & (limit > 0)
        #: 1 / force range per actuator (0: not force limited, no load measured)
        self._inv_range = np.where(limited, 1.0 / np.where(limited, limit, 1.0), 0.0)
        self._warning_ids = [int(w) for w in _DIVERGENCE_WARNINGS]

    def randomize(self, variants: Variants, terrain_models: list | None = None) -> None:
        """Run simulation i on randomized copy ``i % variants.copies`` (sim/randomize.py)."""
        apply_variants(self.batch, self.scene.model, variants, terrain_models)

    def _reset(
        self, ids: np.ndarray, joint_noise: np.ndarray | None, start: StartOffsets | None
    ) -> None:
        self.batch.reset(ids, keyframe=self.scene.home_key_id, stage=mujoco.mjtStage.mjSTAGE_NONE)
        qpos, qvel = self._qpos[ids], self._qvel[ids]
        if joint_noise is not None:
            qpos[:, self.scene.joint_qpos_adr] += joint_noise
            lo, hi = self.scene.joint_range[:, 0], self.scene.joint_range[:, 1]
            qpos[:, self.scene.joint_qpos_adr] = np.clip(qpos[:, self.scene.joint_qpos_adr], lo, hi)
        if start is not None:
            apply_start(qpos, qvel, self.scene.root_qpos_adr, self.scene.root_qvel_adr, start)
        self._qpos[ids], self._qvel[ids] = qpos, qvel
        self.batch.forward(ids)

    def _diverged(self, ids: np.ndarray) -> np.ndarray:
        counts = self.batch.warning[ids][:, self._warning_ids, 0]
        bad = np.any(counts > 0, axis=1)
        bad |= ~np.all(np.isfinite(self._qpos[ids]), axis=1)
        return bad

    def run(
        self,
        params: np.ndarray,
        seconds: float,
        joint_noise: np.ndarray | None = None,
        start: StartOffsets | None = None,
    ) -> EpisodeBatch:
        """Run one episode per row of ``params`` (B, n_params) for ``seconds`` [s].

        Args:
            joint_noise: optional (B, n_joints) offsets [rad] added to the home pose.
            start: optional per-episode turn, lean and speed of the start (sim/start.py).
        """
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        n = params.shape[0]
        if n > self.n_sims:
            raise ValueError(f"{n} episodes requested; this runner holds {self.n_sims}")
        n_control = max(1, round(seconds / self.control_dt))
        ids = np.arange(n)
        self._reset(ids, joint_noise, start)
        root = self.scene.root_qpos_adr
        initial = self._qpos[ids, root : root + 7].copy()
        if self.closed_loop:
            states, diverged, fallen, steps, load2 = self._run_closed_loop(params, ids, n_control)
        else:
            states, diverged, load2 = self._run_open_loop(params, ids, n_control)
            fallen, steps = np.zeros(n, dtype=bool), np.full(n, n_control)
        states = np.concatenate([initial[:, None], states], axis=1)
        diverged |= ~np.all(np.isfinite(states), axis=(1, 2))
        trajectory = RootTrajectory(pos=states[..., :3], quat=states[..., 3:7])
        effort = episode_effort(load2, steps)
        score = self.task.score(trajectory, diverged, fallen, effort)
        warnings = self.batch.warning[ids][:, :, 0].sum(axis=1)
        return EpisodeBatch(score=score, trajectory=trajectory, warnings=warnings, steps=steps)

    def _run_open_loop(self, params: np.ndarray, ids: np.ndarray, n_control: int):
        times = np.arange(n_control) * self.control_dt
        targets = self.controller.trajectory(params, times)  # (B, T, nu)
        control = np.repeat(targets, self.n_substeps, axis=1)
        root = self.scene.root_qpos_adr
        diverged = np.zeros(len(ids), dtype=bool)
        nstep, nu = n_control * self.n_substeps, self.scene.model.nu
        try:
            out = self.batch.rollout(
                nstep, control=control, record=("qpos", "actuator_force"), ids=ids
            )
            record, force = out["qpos"], out["actuator_force"]
        except mj_batch.SimulationError as exc:
            diverged[np.isin(ids, exc.ids)] = True
            record = np.full((len(ids), nstep, self.scene.model.nq), np.nan)
            force = np.zeros((len(ids), nstep, nu))
        states = record[:, self.n_substeps - 1 :: self.n_substeps, root : root + 7]
        load = force * self._inv_range  # every physics step: torque peaks between samples count
        load2 = np.einsum("btu,btu->bu", load, load) / self.n_substeps
        return states, diverged | self._diverged(ids), load2

    def _run_closed_loop(self, params: np.ndarray, ids: np.ndarray, n_control: int):
        root = self.scene.root_qpos_adr
        states = np.empty((len(ids), n_control, 7))
        diverged = np.zeros(len(ids), dtype=bool)
        fallen = np.zeros(len(ids), dtype=bool)
        steps = np.full(len(ids), n_control)
        load2 = np.zeros((len(ids), self.scene.model.nu))
        everyone = len(ids) == self.n_sims and np.array_equal(ids, np.arange(self.n_sims))
        for k in range(n_control):
            running = ~(diverged | fallen)
            if not running.any():
                states[:, k:] = self._qpos[ids, None, root : root + 7]
                break
            # while every simulation runs, work on the live arrays (no copies)
            whole = everyone and bool(running.all())
            rows = slice(None) if whole else ids[running]
            state = SimState(
                self._qpos[rows], self._qvel[rows], self._xpos[rows], self._sensordata[rows]
            )
            down = self.task.fallen(state)
            if down.any():
                ended = np.flatnonzero(running)[down]
                fallen[ended] = True
                steps[ended] = k
                running &= ~fallen
                whole, rows = False, ids[running]
                keep = ~down
                state = state.take(keep)
            if running.any():
                obs = self.task.observe(state)
                t = np.full(int(running.sum()), k * self.control_dt)
                self._ctrl[rows] = self.controller.targets(params[running], obs, t)
                try:
                    for _ in range(self.n_substeps):  # the load of every physics step
                        self.batch.step(None if whole else rows)
                        load = self._force[rows] * self._inv_range
                        load2[running] += load * load / self.n_substeps
                except mj_batch.SimulationError as exc:
                    diverged[np.isin(ids, exc.ids)] = True
                newly = running & ~diverged
                diverged[newly] |= self._diverged(ids[newly])
                steps[running & diverged] = k + 1
            states[:, k] = self._qpos[ids, root : root + 7]
        return states, diverged, fallen, steps, load2
