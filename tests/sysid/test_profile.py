"""The friction profile: from a friction far off, the scan finds the valley the log
pins, and its interval holds the truth while the other scales stay where they were."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim2real.sim.character import load_character
from sim2real.sim.servo import ServoUncertainty
from sim2real.sysid import Replay, load_telemetry
from sim2real.sysid.profile import PROFILE_POINTS, PROFILE_TOLERANCE, friction_profile
from tests.sim.conftest import SETTLE_S
from tests.sysid.conftest import KV_RIG


@pytest.fixture(scope="module")
def replay(kv_log: Path) -> Replay:
    return Replay(load_character("spider"), load_telemetry(kv_log), 8, settle_s=SETTLE_S)


def test_the_profile_leaves_a_wrong_friction_for_the_truth(replay: Replay) -> None:
    """A start whose friction is 4 x too low (the rest right) replays worse than the
    profile's best, which lies within 30 % of the truth, inside its own interval."""
    start = replace(KV_RIG, friction_scale=KV_RIG.friction_scale / 4)
    start_rmse = float(replay.rmse([start])[0])
    profile = friction_profile(replay, start, start_rmse, iterations=2)
    assert profile.rmse < start_rmse
    assert profile.deviation.friction_scale == pytest.approx(KV_RIG.friction_scale, rel=0.3)
    assert profile.deviation.latency_s == start.latency_s
    low, high = profile.friction_interval()
    assert low < KV_RIG.friction_scale < high
    assert high / low < 16  # narrower than the search's whole range: the log pins it
    assert len(profile.friction) == PROFILE_POINTS and profile.consistent.any()
    assert np.all(profile.ssr[profile.consistent] <= (1 + PROFILE_TOLERANCE) * profile.ssr.min())
    assert math.isfinite(profile.rmse) and profile.evaluations > PROFILE_POINTS


def test_widen_holds_the_interval_and_the_refitted_scales(replay: Replay) -> None:
    profile = friction_profile(replay, KV_RIG, float(replay.rmse([KV_RIG])[0]), iterations=1)
    fitted = profile.deviation
    width = profile.widen(fitted, ServoUncertainty(kp_scale=0.01, latency_s=0.002))
    low, high = profile.friction_interval()
    assert fitted.friction_scale - width.friction_scale <= low
    assert fitted.friction_scale + width.friction_scale >= high
    consistent = profile.scales[profile.consistent]
    assert np.all(np.abs(consistent[:, 0] - fitted.kp_scale) <= width.kp_scale + 1e-12)
    assert width.kp_scale >= 0.01 and width.latency_s == 0.002  # never narrower
    summary = profile.summary()
    assert summary["friction_interval"] == [low, high]
    assert min(summary["relative_ssr"]) == 1.0
