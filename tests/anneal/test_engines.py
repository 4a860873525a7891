"""Engines: Ray gives the same run as the local threads."""

from __future__ import annotations

import importlib.util
import signal
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim2real.anneal.run import run_anneal
from sim2real.anneal.settings import AnnealSettings


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="needs ray (sim2real[ray])")
def test_ray_engine_matches_the_local_engine(tmp_path: Path) -> None:
    import ray

    settings = AnnealSettings(
        character="spider",
        out=tmp_path / "local",
        seed=5,
        iterations=12,
        episode_seconds=0.5,
        chains=2,
        scheme="tempering",
        exchange_every=3,
    )
    (tmp_path / "local").mkdir()
    (tmp_path / "ray").mkdir()
    local = run_anneal(settings, progress=False)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        remote = run_anneal(replace(settings, out=tmp_path / "ray", engine="ray"), progress=False)
    finally:
        ray.shutdown()
        for number, handler in handlers.items():  # ray.init installs its own
            signal.signal(number, handler)
    assert remote.result.fbest == local.result.fbest
    assert np.array_equal(remote.result.xbest, local.result.xbest)
    assert (tmp_path / "ray" / "anneal.csv").read_bytes() == (
        tmp_path / "local" / "anneal.csv"
    ).read_bytes()
