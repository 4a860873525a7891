"""System identification: fit the servo model to a deploy run's telemetry, by replay.

A deploy run logs, each control cycle k, when it began (``t_s``), when its state
read returned (``read_ms``), the targets it sent and when (``sent_ms``), and the
joint positions it read (deploy/telemetry.py). ``Replay`` plays those commands to
the rig's character in MuJoCo: it starts from the home keyframe, holds the home
pose for ``settle_s`` (the deploy loop starts from rest at home), then switches
each actuator's target at ``t_s + sent_ms``, physics step by physics step. The
simulated joint angles, read at ``t_s + read_ms / 2`` and rounded to whole
encoder ticks as the servos report them, are compared with the logged ones.

Many servo deviations (sim/servo.py ``ServoDeviation``: kp, damping and friction
scales, extra latency) are replayed at once as mujoco.batch per-simulation fields.
``fit`` anneals the deviation that minimises the replay RMSE with sim2real's own
annealer (optim/), on a short schedule of its own. kv is not fitted:
joint damping and the actuator's kv act the same on position data and damping
(the torque-speed line) is the one the servo model derives from the data sheet.
"""

from __future__ import annotations

import csv
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from mujoco import batch as mj_batch

from sim2real.errors import ConfigError
from sim2real.optim import Annealer, ParameterSpace, Schedule
from sim2real.sim.character import Character
from sim2real.sim.servo import HISTORY_S, ServoDeviation, quantize

#: cycles whose state read took longer than this [s] (retries) are left out of the RMSE
MAX_READ_S = 0.010
#: the fitted parameters, in the order of the annealed vector
FIT_KEYS = ("kp_scale", "damping_scale", "friction_scale", "latency_s")


@dataclass(frozen=True)
class Telemetry:
    """The columns of a deploy telemetry CSV that sysid uses.

    Attributes:
        t: (T,) cycle starts [s] since the loop started.
        read, sent: (T,) when the state read returned and the targets went out [s after t].
        targets, positions: (T, J) sent targets and read positions [rad], joint order
            ``joint_names``.
    """

    path: Path
    joint_names: tuple[str, ...]
    t: np.ndarray
    read: np.ndarray
    sent: np.ndarray
    targets: np.ndarray
    positions: np.ndarray

    @property
    def seconds(self) -> float:
        return float(self.t[-1]) if len(self.t) else 0.0


def load_telemetry(path: Path | str) -> Telemetry:
    """Read a ``sim2real deploy --log`` CSV; errors name the file and the column."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except FileNotFoundError as exc:
        raise ConfigError(f"--log {path}: no such file") from exc
    if len(rows) < 3:
        raise ConfigError(f"{path}: needs a header and at least 2 cycles; is it a deploy --log?")
    header = rows[0]
    joints = tuple(c[len("target_") :] for c in header if c.startswith("target_"))
    needed = ["t_s", "read_ms", "sent_ms"]
    needed += [f"target_{j}" for j in joints] + [f"position_{j}" for j in joints]
    missing = [c for c in needed if c not in header]
    if not joints or missing:
        raise ConfigError(
            f"{path}: missing column(s) {', '.join(missing) or 'target_<joint>'}; write it with "
            "`sim2real deploy --log RUN.csv` (read_ms and sent_ms came with sim2real 0.9)"
        )
    try:
        data = np.array([[float(v) for v in row] for row in rows[1:] if row], dtype=np.float64)
    except ValueError as exc:
        raise ConfigError(f"{path}: a value is not a number ({exc})") from exc
    col = {name: i for i, name in enumerate(header)}

    def cols(names: Sequence[str]) -> np.ndarray:
        return data[:, [col[n] for n in names]]

    return Telemetry(
        path=path,
        joint_names=joints,
        t=data[:, col["t_s"]],
        read=data[:, col["read_ms"]] / 1000.0,
        sent=data[:, col["sent_ms"]] / 1000.0,
        targets=cols([f"target_{j}" for j in joints]),
        positions=cols([f"position_{j}" for j in joints]),
    )


class Replay:
    """The commands of ``telemetry`` replayed on ``character``, for many deviations at once.

    Args:
        character: the rig's character (its scene is the nominal servo model).
        telemetry: the run to replay.
        n_sims: the most deviations one call replays.
        threads: MuJoCo worker threads (0: all CPUs).
        settle_s: time at rest in the home pose before the first cycle [s].
    """

    def __init__(
        self,
        character: Character,
        telemetry: Telemetry,
        n_sims: int,
        threads: int = 0,
        settle_s: float = 1.0,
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

    def positions(self, deviations: Sequence[ServoDeviation]) -> np.ndarray:
        """(n, T, J) simulated joint readings [rad] for each deviation, ticks included."""
        n = len(deviations)
        if not 1 <= n <= self.n_sims:
            raise ValueError(f"{n} deviations; this replay holds 1..{self.n_sims}")
        base, f = self._base, self._fields
        for i, dev in enumerate(deviations):
            if not 0.0 <= dev.latency_s <= HISTORY_S:
                raise ValueError(f"latency {dev.latency_s} s outside [0, {HISTORY_S}] s")
            f["actuator_gainprm"][i, :, 0] = base["gain"] * dev.kp_scale
            f["actuator_biasprm"][i, :, 1] = base["bias"] * dev.kp_scale
            f["dof_damping"][i, self._servo_dofs] = base["damping"] * dev.damping_scale
            f["dof_frictionloss"][i, self._servo_dofs] = base["friction"] * dev.friction_scale
            f["actuator_delay"][i] = base["delay"] + dev.latency_s
        ids = np.arange(n)
        self.batch.reset(ids, keyframe=self.character.scene.home_key_id)
        record = self.batch.rollout(len(self.control), control=self.control, ids=ids)["qpos"]
        q = record[:, self.samples][:, :, self._qpos_adr]
        return quantize(q, self.quantum)

    def rmse(self, deviations: Sequence[ServoDeviation]) -> np.ndarray:
        """(n,) RMSE [rad] between simulated and logged positions, over every joint."""
        error = self.positions(deviations) - self.telemetry.positions[None]
        error = error[:, self.valid]
        out = np.sqrt(np.mean(error**2, axis=(1, 2)))
        return np.where(np.isfinite(out), out, np.inf)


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


@dataclass(frozen=True)
class SysidResult:
    """What ``fit`` found.

    Attributes:
        fitted: the best deviation. rmse_before, rmse_after: replay RMSE [rad] with
            the nominal model and with ``fitted``. log: (iteration, rmse [rad]) of the
            annealing's current state.
    """

    fitted: ServoDeviation
    rmse_before: float
    rmse_after: float
    evaluations: int
    iterations: int
    seconds: float
    log: list[tuple[int, float]]

    def summary(self) -> dict[str, Any]:
        return {
            "fitted": asdict(self.fitted),
            "latency_ms": self.fitted.latency_s * 1000.0,
            "rmse_before_rad": self.rmse_before,
            "rmse_after_rad": self.rmse_after,
            "rmse_before_deg": math.degrees(self.rmse_before),
            "rmse_after_deg": math.degrees(self.rmse_after),
            "rmse_reduction": 1.0 - self.rmse_after / self.rmse_before,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "seconds": self.seconds,
        }


def _deviation(x: np.ndarray, step_s: float) -> ServoDeviation:
    """The deviation of annealed vector ``x``; latency in whole physics steps of ``step_s``.

    MuJoCo's actuator delay holds each command for whole physics steps, so latencies
    within one step replay alike: rounding them keeps the fit off those flat shelves.
    """
    return ServoDeviation(
        kp_scale=float(math.exp(x[0])),
        damping_scale=float(math.exp(x[1])),
        friction_scale=float(math.exp(x[2])),
        latency_s=round(float(x[3]) / 1000.0 / step_s) * step_s,
    )


def fit(
    replay: Replay,
    iterations: int = 400,
    seed: int = 0,
    on_iteration: Callable[[int, float], None] | None = None,
    stages: tuple[float, ...] = (1.0, 0.2),
    moves: int = 1,
    scale: float = 0.2,
) -> SysidResult:
    """Anneal the servo deviation that best replays the telemetry.

    The annealed vector is (ln kp_scale, ln damping_scale, ln friction_scale,
    latency [ms]) within scales 0.25..4 and latency 0..HISTORY_S, from the nominal
    model. The fitness is -ln(RMSE), so that the acceptance rule weighs relative
    changes: a candidate ``scale`` (20 %) worse is kept with probability 1/e at T = 1.

    Args:
        iterations: split evenly over the stages.
        stages: the step constants of each stage as multiples of the coarse ones
            (0.15 in ln-scale for kp and damping, 0.3 for friction, 8 ms); each stage
            anneals T from 1 to 0.001 and starts from the previous one's best.
        moves: parameters moved per iteration.
        on_iteration: called with (iteration, best RMSE [rad]) as the fit goes.
    """
    started = time.monotonic()
    nominal = float(replay.rmse([ServoDeviation()])[0])
    if not math.isfinite(nominal):
        raise ConfigError("the nominal replay diverged: is this telemetry from this rig?")
    wide = math.log(4.0)
    space = ParameterSpace(
        names=FIT_KEYS,
        groups=("scale", "scale", "scale", "latency"),
        lower=np.array([-wide, -wide, -wide, 0.0]),
        upper=np.array([wide, wide, wide, HISTORY_S * 1000.0]),
        periodic=np.zeros(4, dtype=bool),
    )
    coarse_k = np.array([0.15, 0.15, 0.3, 8.0])  # ln-scale, ln-scale, ln-scale, ms
    x, f = np.zeros(4), -math.log(nominal)
    log: list[tuple[int, float]] = []
    evaluations = 0
    per_stage = max(1, iterations // len(stages))
    for stage, step_k in enumerate(coarse_k * size for size in stages):
        schedule = Schedule(
            t_initial=1.0,
            t_final=0.001,
            rate=0.001 ** (1.0 / per_stage),
            moves_per_iteration=moves,
            fitness_scale=scale,
        )
        annealer = Annealer(space, step_k, schedule, seed + stage, x, per_stage)
        offset = stage * per_stage
        while not annealer.stop():
            candidates = annealer.ask(replay.n_sims)
            rmse = replay.rmse([_deviation(c, replay.dt) for c in candidates])
            for row in annealer.tell(-np.log(rmse)):
                log.append((offset + row.iteration, math.exp(-row.fitness)))
                if on_iteration is not None:
                    on_iteration(offset + row.iteration, math.exp(-row.best_fitness))
        result = annealer.result()
        evaluations += result.evaluations
        if result.fbest >= f:
            x, f = result.xbest, result.fbest
    return SysidResult(
        fitted=_deviation(x, replay.dt),
        rmse_before=nominal,
        rmse_after=math.exp(-f),
        evaluations=evaluations,
        iterations=len(stages) * per_stage,
        seconds=time.monotonic() - started,
        log=log,
    )
