"""The friction profile: where the log pins the gearbox friction, and where it does not.

Friction's effect on a gait log is small beside kp's and rough in shape (stick-slip
events come and go as it changes), so Levenberg–Marquardt from one start can stop in a
local minimum: on the 20 s virtual-chain log of a stiff rig
(hardware/servo_deviations/d3_stiff.toml, friction × 0.6) it stopped at × 1.37, while
× 0.8 and × 0.6 replay better. ``friction_profile`` therefore scans friction over the
search's whole range (PROFILE_POINTS values, evenly spaced in ln-scale from ÷ BOUND to
× BOUND) at the fit's latency, refitting kp, kv and damping at each (friction held),
and then:

- the best point, polished by a full four-scale LM, becomes the fit when it replays
  better than the refinement's;
- every friction whose refitted SSR is within PROFILE_TOLERANCE of the best is
  consistent with the log; friction's interval runs one grid step beyond the lowest and
  the highest of them (the truth may lie between grid points);
- each other scale's interval is widened to hold its refitted values at those points
  (they move with friction along the valley).

PROFILE_TOLERANCE is set from the profiles themselves (README.md, "The sim-to-real loop"):
on the virtual chain's 20 s logs of four rigs the profile is a clear valley where
friction matters, but where it hardly does (the stiff rig, whose kp is 1.3 × the
model's) it is flat within ~10 % from × 0.25 to × 1.6 and rough: neighbouring points,
26 % apart, differ by up to 11 % as single stick-slip events come and go. Differences
smaller than that are not evidence. The virtual chain alone set it (its replies land
up to a physics step off the host's clock); nothing here has touched a real servo, and
a real rig's unmodelled effects make the floor no lower.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from sim2real.sim.servo import ServoDeviation, ServoUncertainty
from sim2real.sysid.refine import (
    BOUND,
    SCALE_KEYS,
    SSR_TOLERANCE,
    _deviation,
    _errors,
    _lm,
    _ssr,
    lm_points,
)
from sim2real.sysid.replay import Replay

#: friction values scanned, log-spaced over [1 / BOUND, BOUND] (steps of × 1.26)
PROFILE_POINTS = 13
#: a refitted SSR within this fraction of the best is consistent with the log (module doc)
PROFILE_TOLERANCE = SSR_TOLERANCE
#: the scales refitted at each friction (indices into SCALE_KEYS; friction is index 3)
_FREE = (0, 1, 2)
_FRICTION = 3


@dataclass(frozen=True)
class FrictionProfile:
    """A scan of friction with the other scales refitted at each value.

    Attributes:
        friction: (P,) friction scales scanned. ssr: (P,) their refitted sums of squared
            residuals [rad²]. scales: (P, 3) refitted kp, kv and damping scales.
        deviation, rmse: the best fit found (the polished best point, or the start when
            that replays better) and its RMSE in whole ticks [rad].
        consistent: (P,) which points are within PROFILE_TOLERANCE of the best SSR.
        evaluations: replays used.
    """

    friction: np.ndarray
    ssr: np.ndarray
    scales: np.ndarray
    deviation: ServoDeviation
    rmse: float
    consistent: np.ndarray
    evaluations: int

    def friction_interval(self) -> tuple[float, float]:
        """(low, high) friction scales consistent with the log, one grid step beyond
        the outermost consistent points (at most the search's range)."""
        ratio = float(self.friction[1] / self.friction[0])
        inside = self.friction[self.consistent]
        return (
            max(float(inside.min()) / ratio, 1.0 / BOUND),
            min(float(inside.max()) * ratio, BOUND),
        )

    def widen(self, fitted: ServoDeviation, width: ServoUncertainty) -> ServoUncertainty:
        """``width`` grown so that ``fitted`` ± it holds every consistent point's scales
        and friction's interval."""
        low, high = self.friction_interval()
        grown = {
            "friction_scale": max(
                width.friction_scale, fitted.friction_scale - low, high - fitted.friction_scale
            )
        }
        for column, index in enumerate(_FREE):
            key = SCALE_KEYS[index]
            spread = np.abs(self.scales[self.consistent, column] - getattr(fitted, key))
            grown[key] = max(getattr(width, key), float(spread.max()))
        return replace(width, **grown)

    def summary(self) -> dict[str, object]:
        low, high = self.friction_interval()
        best = float(self.ssr.min())
        return {
            "friction_scale": self.friction.tolist(),
            "relative_ssr": (self.ssr / best).tolist(),
            "kp_kv_damping_scale": self.scales.tolist(),
            "tolerance": PROFILE_TOLERANCE,
            "friction_interval": [low, high],
        }


def friction_profile(
    replay: Replay, start: ServoDeviation, start_rmse: float, iterations: int = 3
) -> FrictionProfile:
    """Scan friction from ``start`` (its latency and other scales as the starting point
    of every refit); ``iterations`` LM steps per point (module docstring)."""
    latency = start.latency_s
    base = np.log([getattr(start, key) for key in SCALE_KEYS])
    friction = np.exp(np.linspace(-math.log(BOUND), math.log(BOUND), PROFILE_POINTS))
    thetas = np.repeat(base[None], PROFILE_POINTS, axis=0)
    thetas[:, _FRICTION] = np.log(friction)
    points = list(thetas)
    ssr, used = lm_points(replay, points, [latency] * PROFILE_POINTS, iterations, _FREE)
    thetas = np.stack(points)
    if iterations == 0:
        ssr = np.array([_ssr(r) for r in _errors(replay, [_deviation(t, latency) for t in thetas])])
        used += PROFILE_POINTS
    best = int(np.argmin(ssr))
    polished = {latency: thetas[best].copy()}
    used += _lm(replay, polished, [latency], iterations)
    candidate = _deviation(polished[latency], latency)
    rmse = float(replay.rmse([candidate])[0])
    used += 1
    deviation, out_rmse = (candidate, rmse) if rmse < start_rmse else (start, start_rmse)
    return FrictionProfile(
        friction=friction,
        ssr=ssr,
        scales=np.exp(thetas[:, list(_FREE)]),
        deviation=deviation,
        rmse=out_rmse,
        consistent=ssr <= (1.0 + PROFILE_TOLERANCE) * ssr.min(),
        evaluations=used,
    )
