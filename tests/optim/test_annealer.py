"""The annealer finds a known optimum, is deterministic, and look-ahead never changes a run."""

from __future__ import annotations

import hashlib
from dataclasses import replace

import numpy as np
import pytest

from sim2real.optim import Annealer, ParameterSpace, Schedule

OPTIMUM = np.array([1.5, -2.0, 0.25, 3.0, -0.75, 0.0])


def _space() -> ParameterSpace:
    n = len(OPTIMUM)
    return ParameterSpace(
        names=tuple(f"x{i}" for i in range(n)),
        groups=("g",) * n,
        lower=np.full(n, -5.0),
        upper=np.full(n, 5.0),
        periodic=np.zeros(n, dtype=bool),
    )


def toy_fitness(x: np.ndarray) -> np.ndarray:
    """A bumpy bowl: global maximum 0 at OPTIMUM, local maxima around it."""
    x = np.atleast_2d(x)
    d = x - OPTIMUM
    return -np.sum(d * d, axis=1) + 0.3 * np.sum(np.cos(3.0 * d) - 1.0, axis=1)


def run(seed: int, candidates: int = 1, iterations: int | None = None) -> Annealer:
    schedule = Schedule(rate=0.999, moves_per_iteration=2, fitness_scale=0.5)
    x0 = np.full(len(OPTIMUM), 4.0)
    annealer = Annealer(_space(), np.full(6, 0.2), schedule, seed, x0, iterations)
    while not annealer.stop():
        annealer.tell(toy_fitness(annealer.ask(candidates)))
    return annealer


def test_finds_the_optimum_of_a_toy_function() -> None:
    result = run(seed=11).result()
    assert result.fbest > -0.01
    assert np.allclose(result.xbest, OPTIMUM, atol=0.08)
    assert result.iterations == Schedule(rate=0.999).n_iterations
    assert "t_final" in result.stop


def test_same_seed_same_run_bit_for_bit() -> None:
    a, b = run(seed=3, iterations=2000), run(seed=3, iterations=2000)
    assert np.array_equal(a.xbest, b.xbest) and a.fbest == b.fbest
    assert np.array_equal(a.x, b.x)


def test_other_seed_other_run() -> None:
    assert not np.array_equal(run(seed=3, iterations=500).x, run(seed=4, iterations=500).x)


@pytest.mark.parametrize("candidates", [2, 3, 8])
def test_look_ahead_gives_the_same_run(candidates: int) -> None:
    sequential = run(seed=5, iterations=1500)
    batched = run(seed=5, candidates=candidates, iterations=1500)
    assert np.array_equal(sequential.xbest, batched.xbest)
    assert np.array_equal(sequential.x, batched.x)
    assert sequential.iteration == batched.iteration == 1500
    assert batched.evaluations >= sequential.evaluations


def test_best_is_kept_even_when_current_gets_worse() -> None:
    annealer = Annealer(_space(), np.full(6, 0.2), Schedule(), 0, np.zeros(6))
    annealer.tell([1.0] * len(annealer.ask()))
    annealer.tell([0.5] * len(annealer.ask()))  # worse, may be kept at T = 1
    annealer.tell([0.2] * len(annealer.ask()))
    assert annealer.result().fbest == 1.0
    assert np.array_equal(annealer.result().xbest, np.zeros(6))


def test_tell_must_match_ask() -> None:
    annealer = Annealer(_space(), np.full(6, 0.2), Schedule(), 0, np.zeros(6))
    annealer.ask()
    with pytest.raises(ValueError):
        annealer.tell([1.0, 2.0])


def _digest(rows: list) -> str:
    fields = [
        (r.iteration, r.temperature, r.fitness, r.best_fitness, r.accepted, r.candidate_fitness)
        for r in rows
    ]
    return hashlib.sha256(repr(fields).encode()).hexdigest()


def test_a_run_is_pinned_bit_for_bit() -> None:
    """The numbers of main before optim/ existed (anneal/annealer.py at 9905624), re-pinned
    when the temperature moved from np.power to libm's pow (optim/schedule.py): the old
    pins held only on AVX-512 CPUs, where numpy's power differs in the last bits; the
    annealer's code was unchanged (8652c17 gives these numbers on a CPU without AVX-512)."""
    space = replace(_space(), periodic=np.array([False] * 5 + [True]))
    schedule = Schedule(rate=0.99, moves_per_iteration=2, fitness_scale=0.5)
    annealer = Annealer(space, np.full(6, 0.2), schedule, 7, np.full(6, 4.0))
    rows = []
    while not annealer.stop():
        candidates = annealer.ask(3)
        rows += annealer.tell(-((candidates - OPTIMUM) ** 2).sum(axis=1))
    assert len(rows) == 689 and annealer.fbest.hex() == "-0x1.6ff8ecddbcfaap-9"
    assert _digest(rows) == "690fdfd51b842f2d5fa3bc04d7b9ffd424e20cf5b276c51ff8fd978dac14e3c2"
