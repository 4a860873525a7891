"""``sim2real bench optimizers``: every optimizer at one budget of episodes, side by side.

Each named variant of ``OPTIMIZERS`` is built for a budget and a seed, then driven the same
way, ask -> simulate -> tell, on its own ``LocalEngine`` of the same character, episode
length, seed (so the same training starts) and threads, until it stops or has used the
budget. Episodes are counted honestly: every simulated episode is one, the start's
evaluation and the look-ahead candidates an annealer throws away included (a candidate
rides ``[anneal] episodes_per_candidate`` episodes; the spider one). No variant ever asks
for more than the budget leaves.

The variants (a registry: add one with a name and a ``Variant`` function):

- ``anneal``: the paper's single chain, no look-ahead, its rate chosen so the schedule
  reaches t_final exactly when the budget is spent;
- ``anneal-lookahead``: the same schedule, with the project's default look-ahead (up to 4
  candidates at once): faster in wall time, but the thrown-away candidates count, so the
  budget runs out before the schedule ends;
- ``chains8``: 8 independent chains in lockstep that adopt the best every iteration, the
  rate chosen so their schedule ends at the budget;
- ``cma``: CMA-ES (pycma, popsize 16, sigma0 a quarter of each bound, the single chain's
  start), as many whole generations as the budget holds;
- ``cma-sigma0.1``: the same with sigma0 a tenth of each bound: the stronger baseline at
  4,000 episodes of the spider (``cma`` is still exploring when the budget ends);
- ``adaptive``: the single chain of ``anneal`` with step factors per parameter group that
  hold a 25 % acceptance (optim/adaptive.py, ``anneal --optimizer adaptive``);
  ``adaptive-0.4`` holds 40 % (Corana's band), which measured worse on the spider;
  ``-floor1``: the factors never below 1, the paper's steps (``--step-floor 1``);
- ``adaptive-floor1-lookahead``: that chain with ``anneal``'s default look-ahead (one
  candidate per core, up to 4), as ``anneal --optimizer adaptive --step-floor 1`` runs it;
  ``-lookahead4``: 4 candidates at once whatever the cores (``--candidates 4``): on 2
  cores each call simulates 2 episodes per thread, which halves the calls and the
  threads' waits, at the cost of more thrown-away candidates;
- ``chains8-adaptive`` / ``chains8-adaptive-floor1``: 8 adapting chains in lockstep;
- ``batch8-adaptive-floor1``: the batch scheme (optim/chains.py): one annealing chain
  that tries 8 candidates per iteration, the best of them put to the Metropolis test.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from sim2real.anneal.engines import LocalEngine
from sim2real.anneal.settings import make_schedule, step_constants
from sim2real.errors import ConfigError
from sim2real.optim import CMAES, Annealer, ChainSet, Schedule
from sim2real.optim.adaptive import AdaptiveAnnealer, StepAdaptation
from sim2real.sim.character import Character, load_character


class Optimizer(Protocol):
    """What the bench drives (optim/: Annealer, ChainSet, CMAES)."""

    evaluations: int
    fbest: float

    def ask(self, n: int = 1) -> np.ndarray: ...
    def tell(self, fitness: np.ndarray) -> list: ...
    def stop(self) -> dict[str, float]: ...


@dataclass(frozen=True)
class Built:
    """A variant built for one run: the optimizer and the most candidates it asks at once."""

    optimizer: Optimizer
    batch: int


#: builds a variant for (character, seed, budget in candidates evaluated)
Variant = Callable[[Character, int, int], Built]


def schedule_of_length(schedule: Schedule, iterations: int) -> Schedule:
    """``schedule`` with the rate that reaches t_final after ``iterations`` iterations."""
    rate = (schedule.t_final / schedule.t_initial) ** (1.0 / max(1, iterations))
    return replace(schedule, rate=rate)


def _task_schedule(character: Character) -> Schedule:
    from sim2real.anneal.settings import AnnealSettings

    return make_schedule(character, AnnealSettings(character=character.name, out=Path(".")))


def _start(character: Character, seed: int) -> np.ndarray:
    """The single chain's start (anneal/settings.py make_annealer)."""
    return character.controller.initial_params(np.random.default_rng([seed, 0]))


def one_chain(look_ahead: int, adaptation: StepAdaptation | None = None) -> Variant:
    """The single chain, ``look_ahead`` candidates at once, its schedule ending at the
    budget (budget - 1 iterations: the start takes one evaluation); with ``adaptation``,
    its steps adapt per group (optim/adaptive.py)."""

    def build(character: Character, seed: int, budget: int) -> Built:
        iterations = max(1, budget - 1)
        schedule = schedule_of_length(_task_schedule(character), iterations)
        space, step_k = character.controller.space, step_constants(character)
        x0 = _start(character, seed)
        if adaptation is None:
            return Built(Annealer(space, step_k, schedule, seed, x0, iterations), look_ahead)
        chain = AdaptiveAnnealer(space, step_k, schedule, seed, x0, iterations, adaptation)
        return Built(chain, look_ahead)

    return build


def chains(
    k: int, scheme: str = "independent", adaptation: StepAdaptation | None = None
) -> Variant:
    """``k`` chains in lockstep, their schedule ending at the budget (each adapting its
    steps with ``adaptation``, optim/adaptive.py)."""

    def build(character: Character, seed: int, budget: int) -> Built:
        iterations = max(1, budget // k - 1)
        schedule = schedule_of_length(_task_schedule(character), iterations)
        rngs = [np.random.default_rng([seed, 0, i]) for i in range(k)]
        x0 = np.stack([character.controller.initial_params(rng) for rng in rngs])
        space, step_k = character.controller.space, step_constants(character)
        chain_set = ChainSet(
            space, step_k, schedule, seed, x0, iterations, scheme=scheme, adaptation=adaptation
        )
        return Built(chain_set, k)

    return build


def cma(popsize: int = 16, sigma0: float = 0.25, bound_phases: bool = False) -> Variant:
    """CMA-ES, as many whole generations as the budget holds after the start's evaluation
    (``bound_phases``: the phases boxed in their range, not wrapped: optim/cmaes.py)."""

    def build(character: Character, seed: int, budget: int) -> Built:
        generations = max(1, (budget - 1) // popsize)
        x0, space = _start(character, seed), character.controller.space
        es = CMAES(space, x0, seed, generations, popsize, sigma0, bound_phases)
        return Built(es, popsize)

    return build


#: the look-ahead of ``anneal``'s default ``--candidates`` (cli/anneal.py): up to 4, one
#: per core
LOOK_AHEAD = max(1, min(os.cpu_count() or 1, 4))

#: the bench's optimizers, by name, in the order they run and are reported
OPTIMIZERS: dict[str, Variant] = {
    "anneal": one_chain(1),
    "anneal-lookahead": one_chain(LOOK_AHEAD),
    "chains8": chains(8),
    "cma": cma(16),
    "cma-sigma0.1": cma(16, 0.1),
    "cma-bounded-phases": cma(16, 0.25, bound_phases=True),
    "cma-sigma0.1-bounded-phases": cma(16, 0.1, bound_phases=True),
    "adaptive": one_chain(1, StepAdaptation()),
    "adaptive-0.4": one_chain(1, StepAdaptation(target=0.4)),
    "chains8-adaptive": chains(8, adaptation=StepAdaptation()),
    "adaptive-floor1": one_chain(1, StepAdaptation(min_factor=1.0)),
    "chains8-adaptive-floor1": chains(8, adaptation=StepAdaptation(min_factor=1.0)),
    "adaptive-floor1-lookahead": one_chain(LOOK_AHEAD, StepAdaptation(min_factor=1.0)),
    "adaptive-floor1-lookahead4": one_chain(4, StepAdaptation(min_factor=1.0)),
    "batch8-adaptive-floor1": chains(8, "batch", StepAdaptation(min_factor=1.0)),
}


@dataclass
class RunTrace:
    """One optimizer's run with one seed: after each batch, the episodes so far, the best
    fitness and the wall seconds since the run started."""

    episodes: list[int] = field(default_factory=list)
    best: list[float] = field(default_factory=list)
    seconds: float = 0.0
    seconds_at: list[float] = field(default_factory=list)

    def reached(self, fitness: float) -> tuple[int, float] | None:
        """(episodes, wall seconds) when the best first reached ``fitness``; None: never."""
        for episodes, best, seconds in zip(self.episodes, self.best, self.seconds_at, strict=True):
            if best >= fitness:
                return episodes, seconds
        return None


def run_one(
    built: Built,
    engine: LocalEngine,
    budget: int,
    per_candidate: int,
    should_stop: Callable[[], bool] = lambda: False,
    clock: Callable[[], float] = time.perf_counter,
) -> RunTrace:
    """Drive ``built`` until it stops, has evaluated ``budget`` candidates or, after a
    batch, ``should_stop()``; episodes = candidates evaluated * ``per_candidate``."""
    optimizer, trace, started = built.optimizer, RunTrace(), clock()
    while not optimizer.stop() and optimizer.evaluations < budget:
        candidates = optimizer.ask(min(built.batch, budget - optimizer.evaluations))
        if optimizer.evaluations + len(candidates) > budget:
            raise RuntimeError(f"an optimizer asked past the budget ({len(candidates)})")
        fitness, _ = engine.evaluate(candidates)
        optimizer.tell(fitness)
        trace.episodes.append(optimizer.evaluations * per_candidate)
        trace.best.append(float(optimizer.fbest))
        trace.seconds_at.append(clock() - started)
        if should_stop():  # after the batch in flight: a run that started has one
            break
    trace.seconds = clock() - started
    return trace


def bench_optimizers(
    character: str = "spider",
    episodes: int = 4000,
    episode_seconds: float = 2.0,
    seeds: tuple[int, ...] = (1, 2, 3),
    threads: int = 0,
    names: list[str] | None = None,
    progress: Callable[[str], None] = lambda line: None,
    should_stop: Callable[[], bool] = lambda: False,
) -> tuple[dict[str, Any], dict[str, list[RunTrace]]]:
    """(the report ``--json`` prints, the traces the plot draws).

    The report: ``{"results": {NAME: {"best": [per seed], "mean": M, "episodes": [per
    seed], "seconds": [per seed]}}}``, best training fitness and wall seconds; with a CMA-ES
    variant among them, also ``"reference": {"optimizer": the cma* of the highest mean,
    "fitness": its mean}`` and per optimizer ``"to_reference": {"episodes": [per seed],
    "seconds": [per seed]}``, when its best first reached that fitness (null: never). The runs
    go seed by seed (seed 1 of every optimizer, then seed 2, ...), so that a change of
    load on a shared machine falls on every optimizer alike. A stop request
    (``should_stop``) ends the run in flight after its batch and reports the runs done so
    far (the cut one included, with its episodes).
    """
    names = list(OPTIMIZERS) if names is None else names
    unknown = [name for name in names if name not in OPTIMIZERS]
    if unknown:
        raise ConfigError(
            f"--optimizers {', '.join(unknown)}: valid optimizers are {', '.join(OPTIMIZERS)}"
        )
    loaded = load_character(character)
    per_candidate = training_episodes(loaded)
    budget = episodes // per_candidate
    if budget < 2:
        raise ConfigError(
            f"--episodes {episodes}: each {loaded.name} candidate rides {per_candidate} "
            f"episodes; give at least {2 * per_candidate}"
        )
    traces: dict[str, list[RunTrace]] = {name: [] for name in names}
    for seed in seeds:  # interleaved: a change of load falls on every optimizer alike
        for name in names:
            if should_stop():
                break
            progress(f"{name} seed {seed}: running ({episodes} episodes)...")
            built = OPTIMIZERS[name](loaded, seed, budget)
            engine = LocalEngine(loaded, built.batch, episode_seconds, seed, threads)
            per_candidate = engine.n_starts * engine.n_copies  # what it simulates
            try:
                trace = run_one(built, engine, budget, per_candidate, should_stop)
            finally:
                engine.close()
            traces[name].append(trace)
            progress(
                f"{name} seed {seed}: best {trace.best[-1]:.4f} after {trace.episodes[-1]} "
                f"episodes, {trace.seconds:.1f} s"
            )
        if should_stop():
            break
    traces = {name: runs for name, runs in traces.items() if runs}
    results: dict[str, Any] = {}
    for name, runs in traces.items():
        best = [run.best[-1] for run in runs]
        results[name] = {
            "best": best,
            "mean": float(np.mean(best)),
            "episodes": [run.episodes[-1] for run in runs],
            "seconds": [round(run.seconds, 2) for run in runs],
        }
    report: dict[str, Any] = {"results": results}
    baselines = {name: r["mean"] for name, r in results.items() if name.startswith("cma")}
    if baselines:
        reference = max(baselines, key=lambda name: baselines[name])
        fitness = baselines[reference]
        report["reference"] = {"optimizer": reference, "fitness": fitness}
        for name, runs in traces.items():
            reached = [run.reached(fitness) for run in runs]
            results[name]["to_reference"] = {
                "episodes": [None if r is None else r[0] for r in reached],
                "seconds": [None if r is None else round(r[1], 2) for r in reached],
            }
    return report, traces


def training_episodes(character: Character) -> int:
    """Episodes one candidate rides (``[anneal] episodes_per_candidate``), as LocalEngine."""
    return int(character.config.anneal.episodes_per_candidate)


def plot_optimizers(traces: dict[str, list[RunTrace]], path: Path, title: str) -> None:
    """Best fitness against episodes: per optimizer its mean over the seeds, shaded between
    the lowest and highest seed (matplotlib: the viz extra)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:
        raise ConfigError("--out: the plot needs matplotlib: pip install 'sim2real[viz]'") from exc
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name, runs in traces.items():
        end = max(run.episodes[-1] for run in runs)
        grid = np.linspace(min(run.episodes[0] for run in runs), end, 200)
        # best so far at each grid point (a step function: the last batch at or before it)
        curves = np.array([_best_at(run, grid) for run in runs])
        mean = np.nanmean(curves, axis=0)
        (line,) = ax.plot(grid, mean, lw=1.6, label=f"{name} ({len(runs)} seeds)")
        if len(runs) > 1:
            low, high = np.nanmin(curves, axis=0), np.nanmax(curves, axis=0)
            ax.fill_between(grid, low, high, color=line.get_color(), alpha=0.2, lw=0)
    ax.set_xlabel("episodes")
    ax.set_ylabel("best training fitness")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _best_at(run: RunTrace, grid: np.ndarray) -> np.ndarray:
    episodes = np.asarray(run.episodes)
    index = np.searchsorted(episodes, grid, side="right") - 1
    best = np.asarray(run.best)[np.clip(index, 0, None)]
    # past its last batch a run that stopped early stays at its best
    return np.where(index >= 0, best, math.nan)
