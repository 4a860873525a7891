"""The commands of a deploy run, replayed on the rig's character in MuJoCo.

``Replay`` plays the logged targets (sysid/telemetry.py) to the character: it starts
from the home keyframe, holds the home pose for ``settle_s`` (the deploy loop starts
from rest at home), then switches each actuator's target at ``t_s + sent_ms``, physics
step by physics step. The simulated joint angles, read at ``t_s + read_ms / 2`` and
rounded to whole encoder ticks as the servos report them, are compared with the
logged ones.

Many servo deviations (sim/servo.py ``ServoDeviation``: kp, kv, damping and
friction scales, extra latency) are replayed at once as mujoco.batch per-simulation fields.

The fit weighs each residual by how well the log can know it. Even the servos that
made a log do not replay it exactly: a reading is taken at an instant the host knows
only roughly (the servo samples somewhere inside the read; the virtual chain's replies
land up to a physics step off the host's clock; a USB adapter adds jitter of its own),
so a joint moving at v rad/s is off by about v times ``TIMING_SIGMA_S``, and ticks and
the contacts' small divergences add ``READ_SIGMA_RAD`` at any speed. So each residual's
variance is ``READ_SIGMA_RAD² + (v TIMING_SIGMA_S)²``, v from the logged positions,
and the fit minimises the weighted sum (weights scaled to a mean of 1, so that the
weighted RMSE is still in radians): slow and reversing joints, where friction shows,
count more than fast swings, whose error is mostly timing. Both sigmas were measured,
not guessed: replaying the virtual chain's 20 s logs of three rigs
(hardware/servo_deviations/d1-d3) with their true servos and regressing the squared
error on v² gives 0.11-0.15 deg and 1.4-2.1 ms. Nothing here has touched a real servo.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from mujoco import batch as mj_batch

from sim2real.errors import ConfigError
from sim2real.sim.character import Character
from sim2real.sim.servo import HISTORY_S, ServoDeviation, quantize
from sim2real.sysid.telemetry import Telemetry

#: cycles whose state read took longer than this [s] (retries) are left out of the RMSE
MAX_READ_S = 0.010
#: how well the host knows the instant a servo sampled its position [s] (module doc)
TIMING_SIGMA_S = 0.0015
#: a reading's error at rest [rad]: whole ticks and unmodelled effects (module doc)
READ_SIGMA_RAD = math.radians(0.13)


class Replay:
    """The commands of ``telemetry`` replayed on ``character``, for many deviations at once.

    Args:
        character: the rig's character (its scene is the nominal servo model).
        telemetry: the run to replay.
        n_sims: the most deviations one call replays.
        threads: MuJoCo worker threads (0: all CPUs).
        settle_s: time at rest in the home pose before the first cycle [s].
        timing_s: sigma of the sample instant [s] the residuals' weights assume (0:
            every residual weighs the same).
    """

    def __init__(
        self,
        character: Character,
        telemetry: Telemetry,
        n_sims: int,
        threads: int = 0,
        settle_s: float = 1.0,
        timing_s: float = TIMING_SIGMA_S,
    ) -> None:
        scene = character.scene
        missing = [j for j in telemetry.joint_names if j not in scene.joint_names]
        if missing:
            raise ConfigError(
                f"{telemetry.path}: joint(s) {', '.join(missing)} are not actuated joints of "
                f"character {character.name!r}; pass the rig the run was logged on (--rig)"
            )
        self.character, self.telemetry, self.n_sims = character, telemetry, n_sims
        model = scene.model
        self.dt = float(model.opt.timestep)
        self.columns = np.array([scene.joint_names.index(j) for j in telemetry.joint_names])
        dofs = model.jnt_dofadr[model.actuator_trnid[:, 0]]
        self._servo_dofs = dofs
        self._qpos_adr = scene.joint_qpos_adr[self.columns]
        self._base = {
            "gain": model.actuator_gainprm[:, 0].copy(),
            "bias": model.actuator_biasprm[:, 1].copy(),
            "bias_kv": model.actuator_biasprm[:, 2].copy(),
            "damping": model.dof_damping[dofs].copy(),
            "friction": model.dof_frictionloss[dofs].copy(),
            "delay": model.actuator_delay.copy(),
        }
        self.batch = mj_batch.Batch(model, n_sims, threads)
        self._fields = {
            name: self.batch.expand(name)
            for name in (
                "actuator_gainprm",
                "actuator_biasprm",
                "dof_damping",
                "dof_frictionloss",
                "actuator_delay",
            )
        }
        home = scene.home_qpos[scene.joint_qpos_adr]
        self.control, self.samples = _timeline(telemetry, self.columns, home, self.dt, settle_s)
        self.valid = telemetry.read <= MAX_READ_S
        self.quantum = 2.0 * math.pi / 4096
        self.sqrt_weights = np.sqrt(_weights(telemetry, self.valid, timing_s))

    def positions(self, deviations: Sequence[ServoDeviation], ticks: bool = True) -> np.ndarray:
        """(n, T, J) simulated joint readings [rad] for each deviation.

        Args:
            ticks: round them to whole encoder ticks as the servos report them (False:
                the smooth angles, for finite differences that ticks would flatten).
        """
        n = len(deviations)
        if not 1 <= n <= self.n_sims:
            raise ValueError(f"{n} deviations; this replay holds 1..{self.n_sims}")
        base, f = self._base, self._fields
        for i, dev in enumerate(deviations):
            if not 0.0 <= dev.latency_s <= HISTORY_S:
                raise ValueError(f"latency {dev.latency_s} s outside [0, {HISTORY_S}] s")
            f["actuator_gainprm"][i, :, 0] = base["gain"] * dev.kp_scale
            f["actuator_biasprm"][i, :, 1] = base["bias"] * dev.kp_scale
            f["actuator_biasprm"][i, :, 2] = base["bias_kv"] * dev.kv_scale
            f["dof_damping"][i, self._servo_dofs] = base["damping"] * dev.damping_scale
            f["dof_frictionloss"][i, self._servo_dofs] = base["friction"] * dev.friction_scale
            f["actuator_delay"][i] = base["delay"] + dev.latency_s
        ids = np.arange(n)
        self.batch.reset(ids, keyframe=self.character.scene.home_key_id)
        record = self.batch.rollout(len(self.control), control=self.control, ids=ids)["qpos"]
        q = record[:, self.samples][:, :, self._qpos_adr]
        return quantize(q, self.quantum) if ticks else q

    def errors(
        self, deviations: Sequence[ServoDeviation], ticks: bool = True, weighted: bool = True
    ) -> np.ndarray:
        """(n, V, J) simulated minus logged positions [rad] on the V cycles the RMSE uses,
        each times the square root of its weight (module doc) unless not ``weighted``."""
        error = (self.positions(deviations, ticks) - self.telemetry.positions[None])[:, self.valid]
        return error * self.sqrt_weights[None] if weighted else error

    def rmse(self, deviations: Sequence[ServoDeviation], weighted: bool = True) -> np.ndarray:
        """(n,) RMSE [rad] between simulated and logged positions, over every joint: the
        weighted one the fit minimises, or the plain one (``weighted=False``) to report."""
        return _rms(self.errors(deviations, weighted=weighted))

    def rmse_both(self, deviations: Sequence[ServoDeviation]) -> tuple[np.ndarray, np.ndarray]:
        """(weighted, plain) ``rmse`` of each deviation, from one replay."""
        plain = self.errors(deviations, weighted=False)
        return _rms(plain * self.sqrt_weights[None]), _rms(plain)


def _rms(errors: np.ndarray) -> np.ndarray:
    """(n,) root mean square of (n, V, J) errors; inf where a replay diverged."""
    out = np.sqrt(np.mean(errors**2, axis=(1, 2)))
    return np.where(np.isfinite(out), out, np.inf)


def _weights(telemetry: Telemetry, valid: np.ndarray, timing_s: float) -> np.ndarray:
    """(V, J) weight of each residual, 1 / (READ_SIGMA_RAD² + (v timing_s)²), scaled to
    a mean of 1; v [rad/s] is the logged positions' rate of change."""
    if len(telemetry.t) < 2 or timing_s <= 0.0:
        return np.ones((int(valid.sum()), telemetry.positions.shape[1]))
    speed = np.gradient(telemetry.positions, telemetry.t, axis=0)[valid]
    weights = 1.0 / (READ_SIGMA_RAD**2 + (speed * timing_s) ** 2)
    return weights / weights.mean()


def _timeline(
    telemetry: Telemetry, columns: np.ndarray, home: np.ndarray, dt: float, settle_s: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per physics step controls (nstep, nu), and the step recorded for each cycle."""
    applied = settle_s + telemetry.t + telemetry.sent  # replay time each target goes out [s]
    sampled = settle_s + telemetry.t + telemetry.read / 2.0
    n_steps = math.ceil((sampled[-1] + dt) / dt) + 1
    step_start = np.arange(n_steps) * dt
    latest = np.searchsorted(applied, step_start, side="right") - 1  # cycle in force
    control = np.repeat(home[None], n_steps, axis=0)
    active = latest >= 0
    sent = np.repeat(home[None], len(telemetry.t), axis=0)
    sent[:, columns] = telemetry.targets
    control[active] = sent[latest[active]]
    # the state recorded after step i is at time (i + 1) dt
    samples = np.clip(np.round(sampled / dt).astype(int) - 1, 0, n_steps - 1)
    return control, samples
