"""Parallel chains: lockstep, both exchange schemes, determinism, state round trip."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest

from sim2real.optim import ChainSet, ParameterSpace, Schedule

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
    with pytest.raises(ValueError, match="batch scheme shares one state every iteration"):
        _chains("batch", exchange_every=5)


@pytest.mark.parametrize(
    ("scheme", "fbest", "swaps", "digest"),
    [
        (
            "independent",
            "-0x1.1994908f20b67p-12",
            0,
            "69e92092e61eee533d1cd427f8947e1138a6ee0f34e37cd2bd5d0a07c9c854c8",
        ),
        (
            "tempering",
            "-0x1.c15b9f57bf46ep-10",
            19,
            "55550a26f7665a2c8ad5388cdd16d8750ead73159c6cbc888af5e1584903b079",
        ),
    ],
)
def test_a_run_is_pinned_bit_for_bit(scheme: str, fbest: str, swaps: int, digest: str) -> None:
    """The numbers of main before optim/ existed (anneal/chains.py at 9905624), re-pinned
    with libm's pow for the temperatures and the ladder (test_annealer.py says why)."""
    optimum = np.array([1.5, -2.0, 0.25, 3.0, -0.75, 0.0])
    space = ParameterSpace(
        names=tuple(f"x{i}" for i in range(N)),
        groups=("g",) * N,
        lower=np.full(N, -5.0),
        upper=np.full(N, 5.0),
        periodic=np.array([False] * 5 + [True]),
    )
    schedule = Schedule(rate=0.99, moves_per_iteration=2, fitness_scale=0.5)
    chains = ChainSet(
        space, np.full(N, 0.2), schedule, 7, np.zeros((3, N)), scheme=scheme, exchange_every=5
    )
    rows = []
    while not chains.stop():
        rows += chains.tell(-((chains.ask() - optimum) ** 2).sum(axis=1))
    fields = [
        (r.iteration, r.temperature, r.fitness, r.best_fitness, r.accepted, r.candidate_fitness)
        for r in rows
    ]
    assert len(rows) == 689 and chains.fbest.hex() == fbest
    assert chains.swaps_accepted == swaps
    assert hashlib.sha256(repr(fields).encode()).hexdigest() == digest


def test_the_batch_scheme_is_one_chain_trying_k_candidates() -> None:
    chains = _chains("batch")
    starts = chains.ask()
    chains.tell(_fitness(starts))
    best_start = starts[int(np.argmax(_fitness(starts)))]
    assert all(np.array_equal(chain.x, best_start) for chain in chains.chains)
    went_down = False
    while not chains.stop():
        shared_x, shared_f = chains.chains[0].x.copy(), chains.chains[0].f
        candidates = chains.ask()
        fitness = _fitness(candidates)
        (row,) = chains.tell(fitness)
        x, f = chains.chains[0].x, chains.chains[0].f
        assert all(np.array_equal(c.x, x) and c.f == f for c in chains.chains)
        best = int(np.argmax(fitness))
        moved = not np.array_equal(x, shared_x)
        assert (not moved and f == shared_f) or (
            np.array_equal(x, candidates[best]) and f == fitness[best]
        )
        # the row says whether the shared state passed the test (a pass onto an equal
        # point is the only one that leaves it where it was)
        assert row.accepted == moved or np.array_equal(candidates[best], shared_x)
        went_down |= moved and f < shared_f
    # the Metropolis test passes a worse best candidate now and then (early, while hot)
    assert went_down
    assert chains.fbest > _fitness(np.zeros(N))[0] + 5.0
    assert chains.evaluations == 4 * (chains.iteration + 1)


def test_the_batch_scheme_is_deterministic_and_resumes_exactly() -> None:
    whole, again = _run(_chains("batch")), _run(_chains("batch"))
    assert whole.fbest == again.fbest and np.array_equal(whole.result().xbest, again.result().xbest)
    first = _run(_chains("batch"), stop_at=60)
    resumed = _chains("batch")
    resumed.restore(json.loads(json.dumps(first.state())))
    _run(resumed)
    assert resumed.fbest == whole.fbest
    assert np.array_equal(resumed.result().xbest, whole.result().xbest)
