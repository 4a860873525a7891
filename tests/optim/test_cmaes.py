"""CMA-ES behind the optimizers' interface: it improves, stays in bounds, wraps phases, is
seeded, and its JSON state resumes it exactly."""

from __future__ import annotations

import json

import numpy as np
import pytest

from sim2real.errors import ConfigError
from sim2real.optim import CMAES, ParameterSpace

pytest.importorskip("cma")

N = 6
SPACE = ParameterSpace(
    names=tuple(f"p{i}" for i in range(N)),
    groups=("weight",) * 4 + ("phase",) * 2,
    lower=np.array([-1.0, -1.0, 0.0, 0.0, 0.0, 0.0]),
    upper=np.array([2.0, 2.0, 0.5, 0.5, 2 * np.pi, 2 * np.pi]),
    periodic=np.array([False] * 4 + [True] * 2),
)
# two optima on the bounds (1.9 near the upper, 0.0 the lower), phases across the wrap
TARGET = np.array([0.5, 1.99, 0.0, 0.25, 0.1, 6.2])


def _fitness(x: np.ndarray) -> np.ndarray:
    d = np.atleast_2d(x) - TARGET
    d[:, 4:] = (d[:, 4:] + np.pi) % (2 * np.pi) - np.pi  # phase distance on the circle
    return -np.sum(d**2, axis=1)


def _run(es: CMAES, generations: int | None = None) -> list:
    rows = []
    while not es.stop() and (generations is None or es.iteration < generations):
        candidates = es.ask(4)
        assert np.all(candidates >= SPACE.lower) and np.all(candidates <= SPACE.upper)
        rows += es.tell(_fitness(candidates))
    return rows


def test_it_maximises_within_the_bounds_and_wraps_the_phases() -> None:
    es = CMAES(SPACE, np.zeros(N), seed=3, max_iterations=80, popsize=8)
    first = es.ask()  # the start alone, evaluated like the annealer's iteration 0
    assert first.shape == (1, N)
    es.tell(_fitness(first))
    start = es.fbest
    rows = _run(es)
    result = es.result()
    assert result.fbest > -1e-4 > start
    assert np.allclose(result.xbest, TARGET, atol=0.02)
    assert result.evaluations == 1 + 80 * 8 and result.iterations == 80
    assert result.stop == {"iterations": 80.0}
    assert [row.iteration for row in rows] == list(range(1, 81))
    assert rows[-1].best_fitness == result.fbest and rows[-1].temperature < 0.25


def test_the_run_depends_on_the_seed_alone() -> None:
    def best(seed: int) -> np.ndarray:
        np.random.seed(99)  # whatever the global generator is doing
        es = CMAES(SPACE, np.zeros(N), seed=seed, max_iterations=10)
        np.random.random(5)
        _run(es)
        return es.result().xbest

    assert np.array_equal(best(1), best(1))
    assert not np.array_equal(best(1), best(2))


def test_state_round_trip_resumes_identically() -> None:
    whole = CMAES(SPACE, np.zeros(N), seed=5, max_iterations=30)
    whole_rows = _run(whole)
    first = CMAES(SPACE, np.zeros(N), seed=5, max_iterations=30)
    rows = _run(first, generations=12)
    saved = json.loads(json.dumps(first.state()))  # JSON-safe, no pickle
    resumed = CMAES(SPACE, np.zeros(N), seed=5, max_iterations=30)
    resumed.restore(saved)
    assert resumed.iteration == 12 and resumed.evaluations == first.evaluations
    rows += _run(resumed)
    assert rows == whole_rows[: len(rows)] and len(rows) == len(whole_rows)
    assert np.array_equal(resumed.result().xbest, whole.result().xbest)
    assert resumed.result().evaluations == whole.result().evaluations


def test_restore_refuses_another_run_and_a_pending_ask() -> None:
    es = CMAES(SPACE, np.zeros(N), seed=5, max_iterations=30)
    _run(es, generations=2)
    other = CMAES(SPACE, np.zeros(N), seed=6, max_iterations=30)
    with pytest.raises(ValueError, match="another optimizer, seed or budget"):
        other.restore(es.state())
    es.ask()
    with pytest.raises(RuntimeError):
        es.state()
    with pytest.raises(ValueError, match="expected 16"):
        es.tell(np.zeros(3))


def test_without_pycma_the_error_names_the_extra(monkeypatch) -> None:
    import builtins

    real_import = builtins.__import__

    def no_cma(name, *args, **kwargs):
        if name == "cma":
            raise ImportError("no cma")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_cma)
    with pytest.raises(ConfigError, match=r"pip install 'sim2real\[cma\]'"):
        CMAES(SPACE, np.zeros(N), seed=1, max_iterations=3)


def test_bounded_phases_stay_in_their_box_and_are_recorded() -> None:
    """``bound_phases``: pycma boxes the phases too (no wrap needed), and says so."""
    es = CMAES(SPACE, np.zeros(N), seed=3, max_iterations=20, popsize=8, bound_phases=True)
    es.tell(_fitness(es.ask()))
    _run(es)  # asserts every candidate within [lower, upper]
    assert es.settings()["periodic"] == "bounded"
    assert es.result().fbest > -0.05  # near the optimum, phases approached from inside
