"""Parallel chains: lockstep, both exchange schemes, determinism, state round trip, Ray."""

from __future__ import annotations

import importlib.util
import json
import signal
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sim2real.anneal.chains import ChainSet
from sim2real.anneal.run import AnnealSettings, run_anneal
from sim2real.anneal.schedule import Schedule
from sim2real.controllers.base import ParameterSpace

N = 6
SPACE = ParameterSpace(
    names=tuple(f"p{i}" for i in range(N)),
    groups=("weight",) * N,
    lower=np.full(N, -5.0),
    upper=np.full(N, 5.0),
    periodic=np.zeros(N, dtype=bool),
)
TARGET = np.linspace(-2.0, 2.0, N)
SCHEDULE = Schedule(rate=0.98, moves_per_iteration=2, fitness_scale=0.5)


def _fitness(x: np.ndarray) -> np.ndarray:
    return -np.sum((np.atleast_2d(x) - TARGET) ** 2, axis=1)


def _chains(scheme: str, k: int = 4, seed: int = 1, **kwargs) -> ChainSet:
    x0 = np.zeros((k, N))
    return ChainSet(SPACE, np.full(N, 0.3), SCHEDULE, seed, x0, scheme=scheme, **kwargs)


def _run(chains: ChainSet, stop_at: int | None = None) -> ChainSet:
    while not chains.stop() and (stop_at is None or chains.iteration < stop_at):
        chains.tell(_fitness(chains.ask()))
    return chains


@pytest.mark.parametrize("scheme", ["independent", "tempering"])
def test_chains_improve_and_are_deterministic(scheme: str) -> None:
    a, b = _run(_chains(scheme)), _run(_chains(scheme))
    assert a.fbest == b.fbest and np.array_equal(a.result().xbest, b.result().xbest)
    assert a.fbest > _fitness(np.zeros(N))[0] + 5.0
    assert a.evaluations == 4 * (a.iteration + 1)
    assert a.fbest != _run(_chains(scheme, seed=2)).fbest


def test_independent_chains_adopt_the_best() -> None:
    chains = _run(_chains("independent", exchange_every=10), stop_at=10)
    leader = max(chains.chains, key=lambda c: c.fbest)
    for chain in chains.chains:
        assert np.array_equal(chain.x, leader.xbest) and chain.f == leader.fbest


def test_tempering_runs_a_ladder_and_swaps() -> None:
    chains = _run(_chains("tempering", exchange_every=5, ladder=8.0))
    scales = [c.temperature_scale for c in chains.chains]
    assert scales[0] == 1.0 and scales[-1] == pytest.approx(8.0) and scales == sorted(scales)
    assert 0 < chains.swaps_accepted <= chains.swaps_proposed
    # swaps move good states down: the coldest chain holds the best current fitness
    assert chains.chains[0].f >= np.median([c.f for c in chains.chains])


@pytest.mark.parametrize("scheme", ["independent", "tempering"])
def test_state_round_trip_continues_exactly(scheme: str) -> None:
    whole = _run(_chains(scheme, exchange_every=7))
    first = _run(_chains(scheme, exchange_every=7), stop_at=60)
    state = json.loads(json.dumps(first.state()))
    resumed = _chains(scheme, exchange_every=7)
    resumed.restore(state)
    _run(resumed)
    assert resumed.fbest == whole.fbest and resumed.swaps_accepted == whole.swaps_accepted
    assert np.array_equal(resumed.result().xbest, whole.result().xbest)


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="at least 2"):
        ChainSet(SPACE, np.full(N, 0.3), SCHEDULE, 0, np.zeros((1, N)))
    with pytest.raises(ValueError, match="unknown scheme"):
        _chains("annealing")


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
