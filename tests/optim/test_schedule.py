"""The schedule follows the paper's section 5 formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim2real.optim import Annealer, ParameterSpace, Schedule


def _space(n: int, low: float = -10.0, high: float = 10.0) -> ParameterSpace:
    return ParameterSpace(
        names=tuple(f"x{i}" for i in range(n)),
        groups=("g",) * n,
        lower=np.full(n, low),
        upper=np.full(n, high),
        periodic=np.zeros(n, dtype=bool),
    )


def test_default_schedule_length() -> None:
    schedule = Schedule()
    # ln(0.001) / ln(0.9998) = 34535.3..., so T first reaches 0.001 at iteration 34,536
    assert schedule.n_iterations == 34536
    assert schedule.temperature(schedule.n_iterations) <= 0.001
    assert schedule.temperature(schedule.n_iterations - 1) > 0.001


def test_temperature_sequence_is_geometric() -> None:
    schedule = Schedule()
    temps = schedule.temperature(np.arange(5))
    assert temps[0] == 1.0
    assert np.allclose(temps[1:] / temps[:-1], 0.9998)


def test_annealer_uses_the_schedule_temperatures() -> None:
    schedule = Schedule(rate=0.9)
    annealer = Annealer(_space(8), np.ones(8), schedule, seed=1, x0=np.zeros(8))
    annealer.tell([0.0] * len(annealer.ask()))
    rows = []
    while not annealer.stop():
        rows += annealer.tell([-1.0] * len(annealer.ask()))  # always worse
    assert [r.iteration for r in rows] == list(range(1, schedule.n_iterations + 1))
    for row in rows:
        assert row.temperature == pytest.approx(0.9 ** (row.iteration - 1))


def test_d_max_is_k_times_t_plus_one() -> None:
    schedule = Schedule()
    assert np.allclose(schedule.max_step(np.array([0.5, 2.0]), 1.0), [1.0, 4.0])
    assert np.allclose(schedule.max_step(np.array([0.5, 2.0]), 0.0), [0.5, 2.0])


@pytest.mark.parametrize("moves", [1, 4, 6])
def test_each_iteration_moves_m_parameters_within_d_max(moves: int) -> None:
    k = np.linspace(0.1, 0.5, 10)
    schedule = Schedule(moves_per_iteration=moves)
    annealer = Annealer(_space(10), k, schedule, seed=5, x0=np.zeros(10))
    annealer.ask()
    annealer.tell([0.0])
    ratios = []
    for iteration in range(1, 400):
        temperature = annealer.temperature_of(iteration)
        delta = annealer.candidate(iteration) - annealer.x
        changed = np.flatnonzero(delta)
        assert len(changed) == moves
        bound = k[changed] * (temperature + 1.0)
        assert np.all(np.abs(delta[changed]) <= bound + 1e-12)
        ratios += list(delta[changed] / bound)
    # r is uniform in [-1, 1]: it fills the interval, both signs
    assert min(ratios) < -0.95 and max(ratios) > 0.95
    assert abs(float(np.mean(ratios))) < 0.1


def test_metropolis_acceptance() -> None:
    schedule = Schedule(fitness_scale=0.05)
    assert schedule.acceptance_probability(0.1, 0.5) == 1.0
    assert schedule.acceptance_probability(0.0, 0.5) == 1.0
    assert schedule.acceptance_probability(-0.05, 1.0) == pytest.approx(math.exp(-1.0))
    assert schedule.acceptance_probability(-0.01, 0.01) == pytest.approx(math.exp(-20.0))


def test_acceptance_rate_falls_with_temperature() -> None:
    """Worse candidates are kept often early and almost never late."""
    schedule = Schedule(rate=0.999, fitness_scale=0.05)
    annealer = Annealer(_space(4), np.ones(4), schedule, seed=2, x0=np.zeros(4))
    annealer.ask()
    annealer.tell([0.0])
    accepted = []
    while not annealer.stop():
        rows = annealer.tell([annealer.f - 0.02] * len(annealer.ask()))
        accepted += [r.accepted for r in rows]
    early, late = np.mean(accepted[:500]), np.mean(accepted[-2000:])
    assert early > 0.5
    assert late < 0.01


@pytest.mark.parametrize(
    "kwargs",
    [{"rate": 1.0}, {"rate": 0.0}, {"t_final": 2.0}, {"moves_per_iteration": 0}],
)
def test_bad_schedules_are_refused(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        Schedule(**kwargs)
