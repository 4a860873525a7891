"""The fit: anneal the servo deviation whose replay best matches the telemetry, then refine.

``fit`` anneals (ln kp_scale, ln kv_scale, ln damping_scale, ln friction_scale,
latency) with sim2real's own annealer (optim/), in stages of shrinking steps, each on
a short schedule of its own, minimising the replay RMSE (sysid/replay.py): the global
search. Then refine.py solves the least-squares problem around the best it found
(Levenberg–Marquardt at that latency and its neighbours) and gives each parameter an
uncertainty, and profile.py scans friction, whose fit has local minima, for a better
one and for the values the log cannot tell from it (the uncertainty grows to hold
them). kv and joint damping both act on speed; they differ where the actuator
saturates (its force range clamps kv's torque, not the joint's damping), which the
gait does at times, so both are identifiable, kv the less well.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from sim2real.errors import ConfigError
from sim2real.optim import Annealer, ParameterSpace, Schedule
from sim2real.sim.servo import HISTORY_S, ServoDeviation, ServoUncertainty
from sim2real.sysid.profile import FrictionProfile, friction_profile
from sim2real.sysid.refine import refine
from sim2real.sysid.replay import Replay

#: the fitted parameters, in the order of the annealed vector
FIT_KEYS = ("kp_scale", "kv_scale", "damping_scale", "friction_scale", "latency_s")


@dataclass(frozen=True)
class SysidResult:
    """What ``fit`` found.

    Attributes:
        fitted: the best deviation. uncertainty: how far off each of its values may
            be (refine.py). rmse_before, rmse_after: replay RMSE [rad] with the nominal
            model and with ``fitted``, every residual weighing the same (the fit itself
            minimises the timing-weighted RMSE, sysid/replay.py). log: (iteration,
            weighted rmse [rad]) of the annealing's current state. seconds: wall time [s]
            of the fit, refinement included.
    """

    fitted: ServoDeviation
    uncertainty: ServoUncertainty
    rmse_before: float
    rmse_after: float
    evaluations: int
    iterations: int
    seconds: float
    log: list[tuple[int, float]]
    profile: FrictionProfile | None = None

    def summary(self) -> dict[str, Any]:
        return {
            "fitted": asdict(self.fitted),
            "uncertainty": asdict(self.uncertainty),
            "latency_ms": self.fitted.latency_s * 1000.0,
            "latency_uncertainty_ms": self.uncertainty.latency_s * 1000.0,
            "rmse_before_rad": self.rmse_before,
            "rmse_after_rad": self.rmse_after,
            "rmse_before_deg": math.degrees(self.rmse_before),
            "rmse_after_deg": math.degrees(self.rmse_after),
            "rmse_reduction": 1.0 - self.rmse_after / self.rmse_before,
            "evaluations": self.evaluations,
            "iterations": self.iterations,
            "seconds": self.seconds,
            "friction_profile": None if self.profile is None else self.profile.summary(),
        }


def _deviation(x: np.ndarray, step_s: float) -> ServoDeviation:
    """The deviation of annealed vector ``x``; latency in whole physics steps of ``step_s``.

    MuJoCo's actuator delay holds each command for whole physics steps, so latencies
    within one step replay alike: rounding them keeps the fit off those flat shelves.
    """
    return ServoDeviation(
        kp_scale=float(math.exp(x[0])),
        kv_scale=float(math.exp(x[1])),
        damping_scale=float(math.exp(x[2])),
        friction_scale=float(math.exp(x[3])),
        latency_s=round(float(x[4]) / 1000.0 / step_s) * step_s,
    )


def fit(
    replay: Replay,
    iterations: int = 200,
    seed: int = 0,
    on_iteration: Callable[[int, float], None] | None = None,
    stages: tuple[float, ...] = (1.0, 0.2),
    moves: int = 1,
    scale: float = 0.2,
    refinement: int = 8,
    on_stage: Callable[[str], None] | None = None,
) -> SysidResult:
    """Anneal the servo deviation that best replays the telemetry.

    The annealed vector is (ln kp_scale, ln kv_scale, ln damping_scale, ln
    friction_scale, latency [ms]) within scales 0.25..4 and latency 0..HISTORY_S, from the nominal
    model. The fitness is -ln(RMSE), so that the acceptance rule weighs relative
    changes: a candidate ``scale`` (20 %) worse is kept with probability 1/e at T = 1.

    Args:
        iterations: split evenly over the stages.
        stages: the step constants of each stage as multiples of the coarse ones
            (0.15 in ln-scale for kp, kv and damping, 0.3 for friction, 8 ms); each
            stage anneals T from 1 to 0.001 and starts from the previous one's best.
        refinement: Levenberg–Marquardt iterations after the annealing (0: none, and
            no uncertainty: all zero).
        moves: parameters moved per iteration.
        on_iteration: called with (iteration, best RMSE [rad]) as the fit goes.
        on_stage: called with "refine" and "friction profile" as those stages begin.
    """
    started = time.monotonic()
    weighted, plain = replay.rmse_both([ServoDeviation()])
    nominal, before = float(weighted[0]), float(plain[0])
    if not math.isfinite(nominal):
        raise ConfigError("the nominal replay diverged: is this telemetry from this rig?")
    wide = math.log(4.0)
    space = ParameterSpace(
        names=FIT_KEYS,
        groups=("scale", "scale", "scale", "scale", "latency"),
        lower=np.array([-wide, -wide, -wide, -wide, 0.0]),
        upper=np.array([wide, wide, wide, wide, HISTORY_S * 1000.0]),
        periodic=np.zeros(5, dtype=bool),
    )
    coarse_k = np.array([0.15, 0.15, 0.15, 0.3, 8.0])  # ln-scales, ms
    x, f = np.zeros(5), -math.log(nominal)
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
    fitted, rmse, uncertainty = _deviation(x, replay.dt), math.exp(-f), ServoUncertainty()
    profile = None
    if refinement > 0:
        if on_stage is not None:
            on_stage("refine")
        refined = refine(replay, fitted, refinement)
        evaluations += refined.evaluations
        uncertainty = refined.uncertainty
        if refined.rmse <= rmse:
            fitted, rmse = refined.deviation, refined.rmse
        if on_stage is not None:
            on_stage("friction profile")
        profile = friction_profile(replay, fitted, rmse)
        evaluations += profile.evaluations
        fitted, rmse = profile.deviation, profile.rmse
        uncertainty = profile.widen(fitted, uncertainty)
    after = float(replay.rmse([fitted], weighted=False)[0])
    evaluations += 1
    return SysidResult(
        fitted=fitted,
        uncertainty=uncertainty,
        rmse_before=before,
        rmse_after=after,
        evaluations=evaluations,
        iterations=len(stages) * per_stage,
        seconds=time.monotonic() - started,
        log=log,
        profile=profile,
    )
