"""Local refinement of a fit, and its uncertainty: Levenberg–Marquardt on the replay.

The annealing (fit.py) finds the basin; ``refine`` then solves the least-squares
problem it lies in. The unknowns are the four continuous ln-scales (kp, kv, damping,
friction); latency is whole physics steps (MuJoCo's actuator delay), so each of a few
latencies is refined on its own and the best kept. The residuals are the replay's
smooth (unticked) joint angles minus the logged ones; the Jacobian is taken by central
differences, all of a step's replays batched (``Replay.errors``).

The uncertainty of each scale (``ServoUncertainty``, absolute half-widths) is, in
ln-scale, ``COVERAGE`` standard errors plus a bound on what the latency's rounding
moves:

- the standard error combines (root sum of squares) the Gauss–Newton covariance
  sigma² (JᵀJ)⁻¹, sigma² inflated by the residuals' correlation length (neighbouring
  cycles' errors are not independent), and the spread of fits on the two disjoint
  halves of the log (each half's cycles alone, a linearised Gauss–Newton step from
  the full fit and one more replayed: half their difference is a standard error of
  the full fit);
- latency is known to one physics step either side (the effective latency of a bus
  lies between steps, and a stiff rig's replay may prefer the step after the true
  one), and the scales move with it: the larger of the differences to the fits at the
  adjacent latencies is added, so the interval holds those fits too;
- and it is never narrower than the log can tell at all: the error surface is rough at
  small steps (stick-slip events, contacts), and a refitted SSR less than
  ``SSR_TOLERANCE`` above the best is no evidence (the friction profile's rule,
  profile.py). Each half-width is at least the shift of that scale, the others refitted,
  that raises the SSR by that much, in the quadratic model of the SSR measured with
  ``TOLERANCE_STEPS`` (the roughness's scale): sqrt(tol SSR (JᵀJ)⁻¹ₖₖ). On the 20 s log
  of the laggy rig D2 the statistical width held kv ± 0.016 and damping ± 0.044 around
  × 1.049 and × 0.959 (truth 1.0 and 1.05), where this gives ± 0.089 and ± 0.099.

A scale the fit left at its bound (× BOUND or ÷ BOUND) is not identified: its
half-width is at least the value itself. Latency's is at least one physics step, or
how far the latency the halves prefer is.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim2real.config import HISTORY_S
from sim2real.sim.servo import ServoDeviation, ServoUncertainty
from sim2real.sysid.replay import Replay

#: the refined ln-scales, in order
SCALE_KEYS = ("kp_scale", "kv_scale", "damping_scale", "friction_scale")
#: standard errors the reported half-width spans at least (about 99.7 % if Gaussian)
COVERAGE = 3.0
#: central-difference steps in ln-scale: 3 %, and 15 % for friction, whose effect on
#: the replay is small and rough at finer steps (stick-slip events come and go)
FD_STEPS = np.array([0.03, 0.03, 0.03, 0.15])
#: a refitted SSR within this fraction of the best is consistent with the log (profile.py)
SSR_TOLERANCE = 0.10
#: the steps in ln-scale of the SSR's quadratic model behind the tolerance's widths (module
#: doc): the scale of the surface's roughness, so that the bumps do not pass for curvature
TOLERANCE_STEPS = np.array([0.1, 0.1, 0.1, 0.3])
#: replays per Jacobian: the point and two per ln-scale
JACOBIAN_REPLAYS = 1 + 2 * len(SCALE_KEYS)
#: every ln-scale free (the Jacobian's and the refinement's default)
ALL_SCALES = tuple(range(len(SCALE_KEYS)))
#: the Levenberg–Marquardt damping tried at each step, times the point's present one
LM_FACTORS = (0.1, 1.0, 10.0)
#: the ln-scales stay within ±ln(this) of the nominal model
BOUND = 4.0


@dataclass(frozen=True)
class Refined:
    """What ``refine`` found: the deviation, its replay RMSE [rad] in whole ticks, its
    uncertainty, and how many replays it took."""

    deviation: ServoDeviation
    rmse: float
    uncertainty: ServoUncertainty
    evaluations: int


def _deviation(theta: np.ndarray, latency_s: float) -> ServoDeviation:
    scales = dict(zip(SCALE_KEYS, (float(math.exp(v)) for v in theta), strict=True))
    return ServoDeviation(**scales, latency_s=latency_s)


def _errors(replay: Replay, deviations: Sequence[ServoDeviation]) -> np.ndarray:
    """(n, V*J) smooth residuals [rad] of each deviation, in batches of replay.n_sims."""
    out = []
    for start in range(0, len(deviations), replay.n_sims):
        chunk = replay.errors(deviations[start : start + replay.n_sims], ticks=False)
        out.append(chunk.reshape(len(chunk), -1))
    return np.concatenate(out)


def _jacobians(
    replay: Replay,
    points: Sequence[tuple[np.ndarray, float]],
    free: Sequence[int] = ALL_SCALES,
    steps: np.ndarray = FD_STEPS,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(residuals, Jacobian (V*J, len(free))) at each (theta, latency), in the ln-scales
    ``free`` (indices into SCALE_KEYS; the others held), all replays batched; central
    differences of ``steps`` (ln-scale)."""
    eye = np.diag(steps)
    per_point = 1 + 2 * len(free)
    devs = []
    for theta, latency in points:
        devs.append(_deviation(theta, latency))
        for k in free:
            devs += [_deviation(theta + eye[k], latency), _deviation(theta - eye[k], latency)]
    e = _errors(replay, devs)
    out = []
    for i in range(len(points)):
        block = e[i * per_point : (i + 1) * per_point]
        columns = [
            (block[1 + 2 * c] - block[2 + 2 * c]) / (2 * steps[k]) for c, k in enumerate(free)
        ]
        out.append((block[0], np.stack(columns, axis=1)))
    return out


def _step(jac: np.ndarray, r: np.ndarray, damping: float) -> np.ndarray:
    """The Levenberg–Marquardt step for residuals ``r`` with Jacobian ``jac``."""
    jtj = jac.T @ jac
    scaled = jtj + damping * np.diag(np.diag(jtj) + 1e-12)
    return -np.linalg.lstsq(scaled, jac.T @ r, rcond=None)[0]


def _ssr(r: np.ndarray) -> float:
    out = float(r @ r)
    return out if math.isfinite(out) else math.inf


def lm_points(
    replay: Replay,
    thetas: list[np.ndarray],
    latencies: Sequence[float],
    iterations: int,
    free: Sequence[int] = ALL_SCALES,
) -> tuple[np.ndarray, int]:
    """Levenberg–Marquardt on each point (``thetas[i]``, ln-scales, at ``latencies[i]``),
    in the ln-scales ``free`` (the others held), the list updated in place, every point's
    replays batched; (each point's SSR after its last step, inf with no step; replays)."""
    n, columns = len(thetas), list(free)
    lambdas = np.full(n, 1e-2)
    ssr = np.full(n, math.inf)
    used = 0
    for _ in range(iterations):
        at = _jacobians(replay, list(zip(thetas, latencies, strict=True)), free)
        trials = []
        for i, (r, jac) in enumerate(at):
            ssr[i] = _ssr(r)
            for factor in LM_FACTORS:
                trial = thetas[i].copy()
                trial[columns] += _step(jac, r, lambdas[i] * factor)
                trials.append(np.clip(trial, -math.log(BOUND), math.log(BOUND)))
        owners = [lat for lat in latencies for _ in LM_FACTORS]
        e = _errors(replay, [_deviation(t, lat) for t, lat in zip(trials, owners, strict=True)])
        used += n * (1 + 2 * len(free)) + len(trials)
        for i in range(n):
            tried = [_ssr(row) for row in e[3 * i : 3 * i + 3]]  # the trials of this point
            k = int(np.argmin(tried))
            if tried[k] < ssr[i]:
                thetas[i], ssr[i] = trials[3 * i + k], tried[k]
                lambdas[i] = max(lambdas[i] * LM_FACTORS[k] / 3.0, 1e-6)
            else:
                lambdas[i] *= 30.0
    return ssr, used


def _lm(
    replay: Replay, thetas: dict[float, np.ndarray], latencies: list[float], iterations: int
) -> int:
    """``lm_points`` on ``thetas`` (ln-scales per latency), in place; replays used."""
    points = [thetas[lat] for lat in latencies]
    _, used = lm_points(replay, points, latencies, iterations)
    thetas.update(zip(latencies, points, strict=True))
    return used


def _rmse(replay: Replay, deviations: list[ServoDeviation]) -> np.ndarray:
    n = replay.n_sims
    chunks = range(0, len(deviations), n)
    return np.concatenate([replay.rmse(deviations[i : i + n]) for i in chunks])


def refine(replay: Replay, start: ServoDeviation, iterations: int = 8) -> Refined:
    """Levenberg–Marquardt from ``start`` at its latency and one physics step either side
    (and one more beyond where the best lies at an end); the best in whole ticks, with
    its uncertainty."""
    dt = replay.dt
    top = math.floor(HISTORY_S / dt + 1e-9)
    theta0 = np.log([getattr(start, key) for key in SCALE_KEYS])
    center = round(start.latency_s / dt)
    steps = [k for k in (center - 1, center, center + 1) if 0 <= k <= top]
    thetas = {k * dt: theta0.copy() for k in steps}
    used = _lm(replay, thetas, [k * dt for k in steps], iterations)
    while True:
        rmse = _rmse(replay, [_deviation(thetas[k * dt], k * dt) for k in steps])
        used += len(steps)
        best = steps[int(np.argmin(rmse))]
        beyond = best - 1 if best == steps[0] else best + 1 if best == steps[-1] else None
        if beyond is None or not 0 <= beyond <= top or len(steps) >= 6:
            break
        thetas[beyond * dt] = thetas[best * dt].copy()
        used += _lm(replay, thetas, [beyond * dt], iterations // 2)
        steps = sorted([*steps, beyond])
    latencies = [k * dt for k in steps]
    index = steps.index(best)
    uncertainty, more = _uncertainty(replay, thetas, latencies, index)
    return Refined(
        _deviation(thetas[best * dt], best * dt), float(np.min(rmse)), uncertainty, used + more
    )


def _correlation_length(r: np.ndarray, n_joints: int) -> float:
    """Cycles over which the residuals stay correlated (1 + 2 sum of autocorrelations)."""
    e = r.reshape(-1, n_joints)
    e = e - e.mean(axis=0)
    var = float(np.mean(e**2))
    if var <= 0:
        return 1.0
    total = 1.0
    for lag in range(1, min(len(e) // 4, 200)):
        rho = float(np.mean(e[lag:] * e[:-lag])) / var
        if rho <= 0.05:
            break
        total += 2.0 * rho
    return total


def _uncertainty(
    replay: Replay, thetas: dict[float, np.ndarray], latencies: list[float], best: int
) -> tuple[ServoUncertainty, int]:
    """The half-widths of the fit at ``latencies[best]`` (module docstring); replays used."""
    lat = latencies[best]
    theta = thetas[lat]
    ((r, jac),) = _jacobians(replay, [(theta, lat)])
    used = JACOBIAN_REPLAYS
    n, p = len(r), len(theta)
    n_joints = len(replay.telemetry.joint_names)
    sigma2 = _ssr(r) / max(n - p, 1) * _correlation_length(r, n_joints)
    cov = sigma2 * np.linalg.pinv(jac.T @ jac)
    se_ln = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    # the two disjoint halves of the log, each fitted alone from the full fit
    rows = np.arange(n) // n_joints
    halves = [rows < rows[-1] / 2, rows >= rows[-1] / 2]
    half_thetas = [theta + _step(jac[m], r[m], 1e-6) for m in halves]
    half_thetas = [np.clip(t, -math.log(BOUND), math.log(BOUND)) for t in half_thetas]
    again = _jacobians(replay, [(t, lat) for t in half_thetas])
    used += 2 * (JACOBIAN_REPLAYS)
    half_thetas = [
        np.clip(t + _step(j[m], res[m], 1e-6), -math.log(BOUND), math.log(BOUND))
        for t, (res, j), m in zip(half_thetas, again, halves, strict=True)
    ]
    spread_ln = np.abs(half_thetas[0] - half_thetas[1]) / 2.0  # a standard error of the full fit
    # latency is known to a physics step either side: so are the scales to what they
    # are at those latencies (the interval holds the fits at the adjacent steps)
    adjacent = [latencies[i] for i in (best - 1, best + 1) if 0 <= i < len(latencies)]
    between_ln = np.max([np.abs(thetas[x] - theta) for x in adjacent] or [0 * theta], axis=0)
    # the log's floor: the shifts that raise the refitted SSR by SSR_TOLERANCE
    ((r_wide, jac_wide),) = _jacobians(replay, [(theta, lat)], steps=TOLERANCE_STEPS)
    used += JACOBIAN_REPLAYS
    floor_ln = np.zeros(len(theta))
    if np.all(np.isfinite(jac_wide)) and math.isfinite(_ssr(r_wide)):  # no diverged replay
        inverse = np.diag(np.linalg.pinv(jac_wide.T @ jac_wide))
        floor_ln = np.sqrt(SSR_TOLERANCE * _ssr(r_wide) * np.clip(inverse, 0.0, None))
    widths = {}
    for k, key in enumerate(SCALE_KEYS):
        scale = math.exp(theta[k])
        # a half-width in ln-scale, as an absolute half-width of the scale (the wider side)
        w = max(COVERAGE * math.hypot(se_ln[k], spread_ln[k]) + between_ln[k], floor_ln[k])
        widths[key] = scale * (math.exp(w) - 1.0)
        if abs(theta[k]) >= math.log(BOUND) - 1e-9:  # at the search's bound: not identified
            widths[key] = max(widths[key], scale)
    # latency: which latency each half prefers, at its own refined scales
    e = _errors(replay, [_deviation(thetas[x], x) for x in latencies])
    used += len(latencies)
    preferred = [latencies[int(np.argmin([_ssr(row[m]) for row in e]))] for m in halves]
    spread_lat = max(abs(x - lat) for x in preferred)
    widths["latency_s"] = max(replay.dt, spread_lat)
    return ServoUncertainty(**widths), used
