"""The safety filter: non-finite targets hold, limits clamp, steps are capped."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.deploy.safety import SafetyFilter, ramp

LOWER, UPPER = np.array([-0.5, -0.6]), np.array([0.5, 0.9])


def _filter(last=(0.0, 0.0), max_step=0.1) -> SafetyFilter:
    return SafetyFilter(LOWER, UPPER, max_step, np.array(last, dtype=float))


def test_targets_inside_the_envelope_pass_unchanged() -> None:
    f = _filter()
    assert np.array_equal(f.apply(np.array([0.05, -0.08])), [0.05, -0.08])
    assert f.counts == {"non_finite": 0, "clamped": 0, "rate_limited": 0}


def test_limits_clamp() -> None:
    f = _filter(last=(0.45, 0.85))
    assert np.allclose(f.apply(np.array([3.0, 2.0])), [0.5, 0.9])
    assert f.counts["clamped"] == 2


def test_step_cap() -> None:
    f = _filter(max_step=0.1)
    out = f.apply(np.array([0.4, -0.5]))
    assert np.allclose(out, [0.1, -0.1]) and f.counts["rate_limited"] == 2
    assert np.allclose(f.apply(np.array([0.4, -0.5])), [0.2, -0.2])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_holds_the_last_target(bad: float) -> None:
    f = _filter(last=(0.2, 0.3))
    out = f.apply(np.array([bad, 0.35]))
    assert out[0] == 0.2 and out[1] == pytest.approx(0.35)
    assert f.counts["non_finite"] == 1
    assert np.all(np.isfinite(f.apply(np.array([np.nan, np.nan]))))


def test_ramp_respects_the_step() -> None:
    poses = ramp(np.array([0.0, 0.0]), np.array([0.35, -0.1]), 0.1)
    assert len(poses) == 4 and np.allclose(poses[-1], [0.35, -0.1])
    steps = np.abs(np.diff(np.stack([np.zeros(2), *poses]), axis=0))
    assert np.all(steps <= 0.1 + 1e-12)
