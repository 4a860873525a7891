"""An annealing run of one character, end to end: anneal, log, checkpoint, save the best.

``run_anneal(settings, observers=...)`` builds the character, its engine and the optimizer
(anneal/settings.py), then loops ask -> simulate -> tell, with a progress bar on stderr.
It writes into ``settings.out``:

- ``anneal.csv``: one row per iteration (anneal/log.py), flushed as it goes;
- ``policy.json``: the best parameters so far, rewritten atomically every
  ``save_every`` iterations, every ``save_every_seconds`` of the run's clock, when a
  stop is requested and at the end;
- ``checkpoint.json``: with it, ``sim2real anneal --resume DIR`` continues the run
  and ends exactly where an uninterrupted one would (anneal/checkpoint.py).

A stop request (``stop``: Ctrl-C, SIGTERM or SIGHUP counted by anneal/interrupt.py) is
honoured between iterations: the iteration in flight finishes, both files are written,
the engine and the observers are closed and the summary says by which signal it stopped.
The engine and observers are closed in a ``finally`` whatever happens.

Everything else a user sees (the live files, the MuJoCo window, the live page, the
final anneal.png) comes from the observers it is handed (anneal/observers.py); the
command line builds them with ``sim2real.viz.run_observers.build_observers``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from tqdm import tqdm

from sim2real.anneal.checkpoint import load_checkpoint, save_checkpoint
from sim2real.anneal.engines import make_engine, randomize_config, run_variants
from sim2real.anneal.interrupt import Interruptible, StopRequest
from sim2real.anneal.log import RunLog
from sim2real.anneal.observers import ObserverFactory, RunContext, RunObserver
from sim2real.anneal.settings import (
    AnnealSettings,
    controller_overrides,
    make_annealer,
    make_schedule,
    servo_fit,
)
from sim2real.errors import ConfigError
from sim2real.optim import CMAES, AdaptiveAnnealer, Annealer, AnnealResult, ChainSet, Schedule
from sim2real.policy.policy_file import save_policy
from sim2real.sim.character import load_character, make_policy
from sim2real.sim.scene import file_sha256


@dataclass(frozen=True)
class RunSummary:
    """What a finished run reports.

    Attributes:
        initial_fitness: fitness of the initial state (iteration 0).
        diverged: episodes whose simulation diverged (each scored worst).
        wall_seconds: duration of the run [s].
        animated: candidates the observers animated (the --visual viewer).
        stopped_by: the signal that stopped the run early ("SIGINT"...), None: it ran out.
    """

    result: AnnealResult
    initial_fitness: float
    diverged: int
    wall_seconds: float
    out: Path
    animated: int = 0
    stopped_by: str | None = None


def resume_anneal(
    run_dir: Path,
    progress: bool = True,
    *,
    observer_factory: ObserverFactory = lambda settings: (),
    stop: StopRequest | None = None,
    clock: Callable[[], float] = time.monotonic,
    threads: int | None = None,
) -> RunSummary:
    """Continue the run in ``run_dir`` from its checkpoint (settings come from there).

    Args:
        observer_factory: builds the run's observers from the checkpoint's settings.
        stop, clock: as for ``run_anneal``.
        threads: MuJoCo worker threads from here on (None: the run's own); the results
            do not depend on it (mujoco.batch is bit-identical at any thread count), so a
            run may continue on a machine with more cores.
    """
    settings, state, counters = load_checkpoint(run_dir, AnnealSettings)
    settings = replace(settings, out=Path(run_dir))
    if threads is not None:
        settings = replace(settings, threads=threads)
    observers = observer_factory(settings)
    return run_anneal(
        settings, progress, observers=observers, resume=(state, counters), stop=stop, clock=clock
    )


def run_anneal(
    settings: AnnealSettings,
    progress: bool = True,
    *,
    observers: Sequence[RunObserver] = (),
    resume: tuple[dict[str, Any], dict[str, Any]] | None = None,
    stop: StopRequest | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> RunSummary:
    """Anneal ``settings.character`` and write the run's files into ``settings.out``.

    Args:
        progress: show a progress bar on stderr.
        observers: watch the run (anneal/observers.py), called in this order; with none,
            only the run's own files are written (no anneal.png: that is
            ``viz.run_observers.FinalPlot``'s).
        resume: (annealer state, counters) of a checkpoint to continue from.
        stop: asked after every iteration; once requested, the run saves and ends early.
        clock: seconds, monotonic: the wall time recorded and ``save_every_seconds``.
    """
    servo, uncertainty = servo_fit(settings.servo_params)
    character = load_character(
        settings.character,
        settings.terrain,
        settings.terrain_seed,
        servo,
        settings.effort_penalty,
        settings.effort_free,
        controller_overrides(settings.anneal_frequency, settings.amplitude_limit),
        settings.copies,
        settings.control_dt,
    )
    schedule = make_schedule(character, settings)
    seconds = settings.episode_seconds or character.config.episode_seconds
    space = character.controller.space
    if schedule.moves_per_iteration > space.size:
        raise ConfigError(
            f"--moves {schedule.moves_per_iteration}: the controller has only {space.size} "
            "parameters"
        )
    annealer = make_annealer(character, settings, schedule)
    n_candidates = settings.chains if settings.chains > 1 else max(1, int(settings.candidates))
    if isinstance(annealer, CMAES):
        n_candidates = annealer.popsize
    engine = make_engine(settings.engine, character, settings, n_candidates, seconds)
    provenance = {
        "command": settings.command,
        "seed": settings.seed,
        **optimizer_provenance(annealer, schedule),
        "iterations": annealer.max_iterations,
        "episode_seconds": seconds,
        "terrain": settings.terrain,
        "terrain_seed": settings.terrain_seed,
        "effort_penalty": character.config.fitness.effort_penalty,
        "effort_free": character.config.fitness.effort_free,
    }
    if settings.anneal_frequency:
        provenance["anneal_frequency"] = True
    if settings.amplitude_limit is not None:
        provenance["amplitude_limit"] = settings.amplitude_limit
    if settings.randomize:
        variants = getattr(engine, "variants", None) or run_variants(
            character, settings.seed, servo, uncertainty
        )
        provenance["randomize"] = {
            **asdict(randomize_config(character, servo, uncertainty)),
            "around_fit": uncertainty is not None,
            "variants": variants.summary(),
        }
    if servo is not None:
        provenance["servo_params"] = {
            "file": str(settings.servo_params),
            "servo": asdict(servo),
            **({"uncertainty": asdict(uncertainty)} if uncertainty is not None else {}),
        }
    if settings.init_policy is not None:
        provenance["init_policy"] = {
            "file": str(settings.init_policy),
            "sha256": file_sha256(Path(settings.init_policy)),
        }
    if settings.chains > 1:
        provenance["chains"] = {
            "chains": settings.chains,
            "scheme": settings.scheme,
            "exchange_every": settings.exchange_every,
            **({"ladder": settings.ladder} if settings.scheme == "tempering" else {}),
        }
    out = Path(settings.out)
    started = clock()
    diverged, initial_fitness, wall_before = 0, float("nan"), 0.0
    csv_rows = 0
    if resume is not None:
        state, counters = resume
        annealer.restore(state)
        diverged = int(counters["diverged"])
        initial_fitness = float(counters["initial_fitness"])
        wall_before = float(counters["wall_seconds"])
        csv_rows = int(counters["csv_rows"])

    def checkpoint() -> None:
        result = annealer.result()
        wall = round(wall_before + clock() - started, 1)
        progress_so_far = {
            "iterations_done": result.iterations,
            "best_fitness": result.fbest,
            "evaluations": result.evaluations,
            "diverged_episodes": diverged,
            "wall_seconds": wall,
        }
        policy = make_policy(character, result.xbest, {**provenance, **progress_so_far})
        save_policy(policy, out / "policy.json")
        counters = {
            "diverged": diverged,
            "initial_fitness": initial_fitness,
            "wall_seconds": wall,
            "csv_rows": annealer.iteration + 1,
        }
        save_checkpoint(out, settings, annealer.state(), counters)

    run = RunContext(settings, character, annealer, seconds, provenance)
    started_observers: list[RunObserver] = []
    try:
        for observer in observers:
            started_observers.append(observer)
            observer.on_start(run)
        bar = _progress_bar(character.name, annealer.max_iterations, progress)
        step_name = "sigma" if isinstance(annealer, CMAES) else "T"
        bar.update(annealer.iteration)
        with bar, RunLog(out, csv_rows) as log:
            last_saved, last_saved_at = annealer.iteration, clock()
            while not annealer.stop():
                candidates = annealer.ask(n_candidates)
                for observer in observers:
                    observer.on_candidates(run, candidates)
                fitness, n_diverged = engine.evaluate(candidates)
                diverged += n_diverged
                rows = annealer.tell(fitness)
                if rows[0].iteration == 0:
                    initial_fitness = rows[0].fitness
                log.write(rows)
                done = rows[-1].iteration
                bar.update(done - bar.n)
                bar.set_postfix(
                    **{step_name: f"{rows[-1].temperature:.4f}"},
                    fitness=f"{annealer.f:.3f}",
                    best=f"{annealer.fbest:.3f}",
                    diverged=diverged,
                    refresh=False,
                )
                if stop is not None and stop.requested:
                    break  # the checkpoint below
                if (
                    done - last_saved >= settings.save_every
                    or clock() - last_saved_at >= settings.save_every_seconds
                ):
                    checkpoint()
                    last_saved, last_saved_at = done, clock()
                with Interruptible(stop):  # a request cuts a live refresh short
                    for observer in observers:
                        observer.on_iteration(run, rows)
                if stop is not None and stop.requested:
                    break
        checkpoint()
        with Interruptible(stop):  # the run's files are written: a request cuts this short
            for observer in observers:
                if stop is not None and stop.requested:
                    break
                observer.on_end(run)
    finally:
        engine.close()
        for observer in reversed(started_observers):
            observer.close()
    return RunSummary(
        result=annealer.result(),
        initial_fitness=initial_fitness,
        diverged=diverged,
        wall_seconds=clock() - started,
        out=out,
        animated=sum(observer.animated for observer in observers),
        stopped_by=None if stop is None else stop.signal_name,
    )


def optimizer_provenance(optimizer: Annealer | ChainSet | CMAES, schedule: Schedule) -> dict:
    """What the policy file records about the optimizer: the annealer's schedule, or
    CMA-ES's settings (``optimizer`` "cma", ``cma``: optim/cmaes.py ``settings``)."""
    if isinstance(optimizer, CMAES):
        return {"optimizer": "cma", "cma": optimizer.settings()}
    chain = optimizer.chains[0] if isinstance(optimizer, ChainSet) else optimizer
    if isinstance(chain, AdaptiveAnnealer):
        return {
            "optimizer": "adaptive",
            "schedule": asdict(schedule),
            "adaptation": asdict(chain.adaptation),
        }
    return {"optimizer": "anneal", "schedule": asdict(schedule)}


def _progress_bar(name: str, total: int, enabled: bool) -> tqdm:
    """The run's progress bar on stderr (refreshed at most once a second)."""
    return tqdm(
        total=total,
        desc=f"anneal {name}",
        unit="it",
        disable=not enabled,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=1.0,
    )
