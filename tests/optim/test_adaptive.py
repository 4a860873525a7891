"""The adaptive annealer: step factors follow acceptance, the rest is the paper's chain."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.optim import Annealer, ParameterSpace, Schedule
from sim2real.optim.adaptive import AdaptiveAnnealer, StepAdaptation
from tests.optim.test_annealer import OPTIMUM, toy_fitness


def _space() -> ParameterSpace:
    n = len(OPTIMUM)
    return ParameterSpace(
        names=tuple(f"x{i}" for i in range(n)),
        groups=("a", "a", "a", "b", "b", "b"),
        lower=np.full(n, -5.0),
        upper=np.full(n, 5.0),
        periodic=np.zeros(n, dtype=bool),
    )


SCHEDULE = Schedule(rate=0.995, moves_per_iteration=2, fitness_scale=0.5)
X0 = np.full(len(OPTIMUM), 4.0)


def _drive(annealer: Annealer, fitness, candidates: int = 1) -> Annealer:
    while not annealer.stop():
        annealer.tell(fitness(annealer.ask(candidates)))
    return annealer


def test_without_an_update_it_is_the_paper_s_chain_bit_for_bit() -> None:
    never = StepAdaptation(window=10**9)
    plain = _drive(Annealer(_space(), np.full(6, 0.2), SCHEDULE, 5, X0), toy_fitness)
    adaptive = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 5, X0, None, never)
    _drive(adaptive, toy_fitness)
    assert adaptive.fbest == plain.fbest
    assert np.array_equal(adaptive.xbest, plain.xbest)


def test_factors_shrink_where_moves_are_rejected_and_grow_where_accepted() -> None:
    """Group a pays for any move, group b is free: a's steps shrink to the floor, b's
    grow to the ceiling."""

    def fitness(x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(x)
        return -1e3 * np.sum(np.abs(x[:, :3] - X0[:3]), axis=1)

    settings = StepAdaptation(target=0.25, window=10, min_factor=0.05, max_factor=4.0)
    annealer = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 1, X0, 400, settings)
    _drive(annealer, fitness)
    factors = annealer.factor_summary()
    assert factors["a"] == pytest.approx(0.05)
    assert factors["b"] == pytest.approx(4.0)


def test_it_finds_the_toy_optimum_and_look_ahead_does_not_change_the_run() -> None:
    one = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 11, X0)
    _drive(one, toy_fitness)
    four = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 11, X0)
    _drive(four, toy_fitness, candidates=4)
    assert one.fbest > -0.05
    assert four.fbest == one.fbest and np.array_equal(four.xbest, one.xbest)


def test_a_restored_state_continues_the_same_run() -> None:
    whole = _drive(AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 3, X0), toy_fitness)
    first = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 3, X0)
    for _ in range(137):
        first.tell(toy_fitness(first.ask(1)))
    second = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 3, X0)
    second.restore(first.state())
    _drive(second, toy_fitness)
    assert second.fbest == whole.fbest and np.array_equal(second.xbest, whole.xbest)
    plain_state = Annealer(_space(), np.full(6, 0.2), SCHEDULE, 3, X0).state()
    with pytest.raises(ValueError, match="adaptive"):
        second.restore(plain_state)


def test_anneal_optimizer_adaptive_records_it(tmp_path) -> None:
    import json

    from sim2real.cli import main

    out = tmp_path / "run"
    args = ["anneal", "spider", "--optimizer", "adaptive", "--iterations", "30"]
    assert (
        main([*args, "--episode-seconds", "0.5", "--threads", "1", "--quiet", "--out", str(out)])
        == 0
    )
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    assert provenance["optimizer"] == "adaptive"
    assert provenance["adaptation"]["target"] == StepAdaptation().target
    chained = tmp_path / "chains"
    assert (
        main(
            [
                *args,
                "--chains",
                "2",
                "--episode-seconds",
                "0.5",
                "--threads",
                "1",
                "--quiet",
                "--out",
                str(chained),
            ]
        )
        == 0
    )
    assert (
        json.loads((chained / "policy.json").read_text())["provenance"]["optimizer"] == "adaptive"
    )


def test_chains_that_adapt_their_steps_restore_and_continue_the_same_run() -> None:
    from sim2real.optim import ChainSet

    def chain_set() -> ChainSet:
        x0 = np.stack([X0, -X0, X0 / 2])
        return ChainSet(
            _space(), np.full(6, 0.2), SCHEDULE, 4, x0, None, adaptation=StepAdaptation()
        )

    whole = _drive(chain_set(), toy_fitness)
    assert all(isinstance(chain, AdaptiveAnnealer) for chain in whole.chains)
    assert whole.fbest > -0.05
    first = chain_set()
    for _ in range(90):
        first.tell(toy_fitness(first.ask()))
    second = chain_set()
    second.restore(first.state())
    _drive(second, toy_fitness)
    assert second.fbest == whole.fbest


def test_step_floor_keeps_the_steps_at_least_the_papers(tmp_path) -> None:
    """``anneal --step-floor 1``: factors only grow (recorded in the provenance); the flag
    without ``--optimizer adaptive`` is a usage error."""
    import json

    from sim2real.cli import main

    out = tmp_path / "run"
    run = ["anneal", "spider", "--iterations", "60", "--episode-seconds", "0.3", "--threads", "1"]
    assert (
        main([*run, "--quiet", "--out", str(out), "--optimizer", "adaptive", "--step-floor", "1"])
        == 0
    )
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    assert provenance["adaptation"]["min_factor"] == 1.0
    factors = json.loads((out / "checkpoint.json").read_text())["annealer"]["adaptation"]["factors"]
    assert min(factors) >= 1.0
    assert main([*run, "--quiet", "--out", str(tmp_path / "plain"), "--step-floor", "1"]) == 2


@pytest.mark.parametrize(("candidates", "window"), [(2, 3), (4, 3), (7, 6)])
def test_a_batch_reaching_an_update_is_filled_past_it_and_the_run_is_unchanged(
    candidates: int, window: int
) -> None:
    """Every batch is full (but the last: a batch never passes two updates, so up to
    window + 1 candidates), the rows are those of one candidate at a time, and the
    candidates past an update that were thrown away are counted."""
    settings = StepAdaptation(window=window)
    one = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 11, X0, 600, settings)
    rows_one = []
    while not one.stop():
        rows_one += one.tell(toy_fitness(one.ask(1)))
    many = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 11, X0, 600, settings)
    rows_many, sizes = [], []
    while not many.stop():
        batch = many.ask(candidates)
        sizes.append(len(batch))
        rows_many += many.tell(toy_fitness(batch))
    assert rows_many == rows_one
    assert np.array_equal(many.xbest, one.xbest) and many.factors.tolist() == one.factors.tolist()
    # batches end short only where the run does (1 is the start's evaluation)
    assert sizes[0] == 1 and all(size == candidates for size in sizes[1:-1])
    assert many.evaluations == sum(sizes) > one.evaluations


def test_candidates_past_an_update_are_dropped_when_one_before_it_is_accepted() -> None:
    settings = StepAdaptation(window=5)
    annealer = AdaptiveAnnealer(_space(), np.full(6, 0.2), SCHEDULE, 2, X0, 100, settings)
    annealer.tell(np.zeros(len(annealer.ask(1))))
    for _ in range(3):
        annealer.tell(np.zeros(len(annealer.ask(1))))  # equal fitness: accepted
    assert annealer.iteration == 3
    factors = annealer.factors.copy()
    batch = annealer.ask(4)  # iterations 4, 5 | 6, 7 past the update at 5
    assert len(batch) == 4
    rows = annealer.tell(np.array([1.0, -50.0, 2.0, 2.0]))  # 4 improves: accepted
    assert [row.iteration for row in rows] == [4] and rows[0].accepted
    assert annealer.iteration == 4 and annealer.evaluations == 1 + 3 + 4
    assert np.array_equal(annealer.factors, factors)  # the update at 5 is still to come
