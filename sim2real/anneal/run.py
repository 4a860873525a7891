"""An annealing run of one character, end to end: anneal, log, save the best policy.

``run_anneal(settings)`` builds the character, its episode runner and the
annealer, then loops ask -> simulate -> tell, with a progress bar. It writes into
``settings.out``:

- ``anneal.csv``: one row per iteration (iteration, temperature, fitness,
  best_fitness, accepted, candidate_fitness), flushed as it goes;
- ``policy.json``: the best parameters so far, rewritten atomically every
  ``save_every`` iterations and at the end;
- ``checkpoint.json``: with it, ``sim2real anneal --resume DIR`` continues the run
  and ends exactly where an uninterrupted one would;
- ``anneal.png``: fitness and temperature against iteration (paper, Figure 3),
  when matplotlib is installed (``pip install 'sim2real[viz]'``).
"""

from __future__ import annotations

import csv
import os
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from sim2real.anneal.checkpoint import load_checkpoint, save_checkpoint
from sim2real.anneal.engines import make_engine, run_variants
from sim2real.errors import ConfigError
from sim2real.optim import Annealer, AnnealResult, ChainSet, LogRow, Schedule
from sim2real.policy.policy_file import save_policy
from sim2real.sim.character import Character, load_character, make_policy

CSV_COLUMNS = (
    "iteration",
    "temperature",
    "fitness",
    "best_fitness",
    "accepted",
    "candidate_fitness",
)


@dataclass(frozen=True)
class AnnealSettings:
    """One run's settings. ``None`` means: take it from the character's task.toml.

    Attributes:
        candidates: candidates simulated at once (look-ahead, see Annealer); the
            result does not depend on it.
        threads: MuJoCo worker threads (0: all CPUs).
        save_every: iterations between policy.json checkpoints.
        live_dir: where to refresh anneal.png and a 2 s clip of the current best
            (best.mp4, with best_policy.json) every ``live_every`` iterations.
        visual: "window" animates the candidates in the MuJoCo viewer as the run goes
            on; "web" serves a live page on ``web_host:web_port`` (127.0.0.1 by default).
        visual_every: the window is handed every n-th candidate.
        chains: K chains in lockstep (optim/chains.py); 1 is the paper's single chain,
            which alone uses the ``candidates`` look-ahead. ``iterations`` counts per chain.
        scheme, exchange_every, ladder: how the chains share (independent / tempering).
        engine: "local" (threads) or "ray" (``ray_address``: a cluster; None: local Ray).
            The engine never changes the result.
        randomize: evaluate each candidate on the task's ``[randomize]`` copies
            (domain randomization, sim/randomize.py).
    """

    character: str
    out: Path
    seed: int = 0
    iterations: int | None = None
    episode_seconds: float | None = None
    terrain: str = "flat"
    terrain_seed: int = 0
    t_initial: float | None = None
    t_final: float | None = None
    rate: float | None = None
    moves: int | None = None
    fitness_scale: float | None = None
    candidates: int = 2
    threads: int = 0
    save_every: int = 500
    command: str = ""
    live_dir: Path | None = None
    live_every: int = 500
    visual: str | None = None
    web_host: str = "127.0.0.1"
    web_port: int = 8765
    visual_every: int = 10
    chains: int = 1
    scheme: str = "independent"
    exchange_every: int = 1
    ladder: float = 10.0
    engine: str = "local"
    ray_address: str | None = None
    randomize: bool = False


def prepare_out_dir(out: Path, force: bool = False) -> None:
    """Create ``out``; refuse a non-empty one unless ``force``, and an unwritable one."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a directory; choose another --out")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise ConfigError(
            f"--out {out}: directory exists and is not empty; choose another --out, or pass "
            "--force to overwrite its files"
        )
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create the directory ({exc.strerror})") from exc
    if not os.access(out, os.W_OK):
        raise ConfigError(f"--out {out}: directory is not writable; choose another --out")


def make_schedule(character: Character, settings: AnnealSettings) -> Schedule:
    """The task's schedule with the command line's overrides applied."""
    cfg = character.config.anneal

    def pick(value: Any, default: Any) -> Any:
        return default if value is None else value

    try:
        return Schedule(
            t_initial=pick(settings.t_initial, cfg.t_initial),
            t_final=pick(settings.t_final, cfg.t_final),
            rate=pick(settings.rate, cfg.rate),
            moves_per_iteration=pick(settings.moves, cfg.moves_per_iteration),
            fitness_scale=pick(settings.fitness_scale, cfg.fitness_scale),
        )
    except ValueError as exc:
        raise ConfigError(f"annealing schedule: {exc}") from exc


def make_annealer(
    character: Character, settings: AnnealSettings, schedule: Schedule
) -> Annealer | ChainSet:
    """One chain (the paper's) or ``settings.chains`` in lockstep, from the run's seed.

    The single chain starts from ``default_rng([seed, 0])``, chain k of several from
    ``default_rng([seed, 0, k])``.
    """
    space, step_k = character.controller.space, step_constants(character)
    controller, seed = character.controller, settings.seed
    if settings.chains <= 1:
        x0 = controller.initial_params(np.random.default_rng([seed, 0]))
        return Annealer(space, step_k, schedule, seed, x0, settings.iterations)
    rngs = [np.random.default_rng([seed, 0, k]) for k in range(settings.chains)]
    x0s = np.stack([controller.initial_params(rng) for rng in rngs])
    try:
        return ChainSet(
            space,
            step_k,
            schedule,
            seed,
            x0s,
            settings.iterations,
            scheme=settings.scheme,
            exchange_every=settings.exchange_every,
            ladder=settings.ladder,
        )
    except ValueError as exc:
        raise ConfigError(f"--chains/--scheme: {exc}") from exc


def step_constants(character: Character) -> np.ndarray:
    """k per parameter, from the task's ``[anneal.step]`` table, by parameter group."""
    step = character.config.anneal.step
    return np.array([step[group] for group in character.controller.space.groups])


def _write_rows(writer: Any, rows: list[LogRow]) -> None:
    for row in rows:
        writer.writerow(
            [
                row.iteration,
                repr(row.temperature),
                repr(row.fitness),
                repr(row.best_fitness),
                int(row.accepted),
                repr(row.candidate_fitness),
            ]
        )


@dataclass(frozen=True)
class RunSummary:
    """What a finished run reports.

    Attributes:
        initial_fitness: fitness of the initial state (iteration 0).
        diverged: episodes whose simulation diverged (each scored worst).
        wall_seconds: duration of the run [s].
        animated: candidates the --visual viewer played.
    """

    result: AnnealResult
    initial_fitness: float
    diverged: int
    wall_seconds: float
    out: Path
    animated: int = 0


def resume_anneal(run_dir: Path, progress: bool = True) -> RunSummary:
    """Continue the run in ``run_dir`` from its checkpoint (settings come from there)."""
    settings, state, counters = load_checkpoint(run_dir, AnnealSettings)
    settings = replace(settings, out=Path(run_dir))
    return run_anneal(settings, progress, resume=(state, counters))


def run_anneal(
    settings: AnnealSettings,
    progress: bool = True,
    resume: tuple[dict[str, Any], dict[str, Any]] | None = None,
) -> RunSummary:
    """Anneal ``settings.character`` and write the run's files into ``settings.out``.

    Args:
        resume: (annealer state, counters) of a checkpoint to continue from.
    """
    character = load_character(settings.character, settings.terrain, settings.terrain_seed)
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
    engine = make_engine(settings.engine, character, settings, n_candidates, seconds)
    provenance = {
        "command": settings.command,
        "seed": settings.seed,
        "schedule": asdict(schedule),
        "iterations": annealer.max_iterations,
        "episode_seconds": seconds,
        "terrain": settings.terrain,
        "terrain_seed": settings.terrain_seed,
    }
    if settings.randomize:
        variants = getattr(engine, "variants", None) or run_variants(character, settings.seed)
        provenance["randomize"] = {
            **asdict(character.config.randomize),
            "variants": variants.summary(),
        }
    if settings.chains > 1:
        provenance["chains"] = {
            "chains": settings.chains,
            "scheme": settings.scheme,
            "exchange_every": settings.exchange_every,
            **({"ladder": settings.ladder} if settings.scheme == "tempering" else {}),
        }
    out = Path(settings.out)
    started = time.monotonic()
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
        wall = round(wall_before + time.monotonic() - started, 1)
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

    live_dir = settings.live_dir or (out / "live" if settings.visual == "web" else None)

    def refresh_live() -> None:
        extra = {"iterations_done": annealer.iteration, "best_fitness": annealer.fbest}
        policy = make_policy(character, annealer.xbest, {**provenance, **extra})
        _write_live(live_dir, out, policy)
        if page is not None:
            stamp = annealer.iteration
            page.update(plot_stamp=stamp, clip_stamp=stamp)

    viewer = page = None
    if settings.visual == "window":
        from sim2real.viz.live_viewer import CandidateViewer

        viewer = CandidateViewer(character, seconds).start()
    if settings.visual == "web":
        from sim2real.viz.web import LivePage

        try:
            page = LivePage(
                settings.live_dir or out / "live",
                character.name,
                settings.web_host,
                settings.web_port,
            ).start()
        except OSError as exc:
            raise ConfigError(
                f"--port {settings.web_port}: cannot serve on {settings.web_host} "
                f"({exc.strerror}); pick another --port"
            ) from exc
        print(f"visual annealing at {page.url}", file=sys.stderr, flush=True)

    bar = tqdm(
        total=annealer.max_iterations,
        desc=f"anneal {character.name}",
        unit="it",
        disable=not progress,
        file=sys.stderr,
        dynamic_ncols=True,
        mininterval=1.0,
    )
    bar.update(annealer.iteration)
    with _open_log(out / "anneal.csv", csv_rows) as handle:
        writer = csv.writer(handle)
        if resume is None:
            writer.writerow(CSV_COLUMNS)
        last_saved = last_live = annealer.iteration
        since_shown = settings.visual_every  # the first candidate is shown
        while not annealer.stop():
            candidates = annealer.ask(n_candidates)
            since_shown += len(candidates)
            if viewer is not None and viewer.window_open and since_shown >= settings.visual_every:
                viewer.show(candidates[0])
                since_shown = 0
            fitness, n_diverged = engine.evaluate(candidates)
            diverged += n_diverged
            rows = annealer.tell(fitness)
            if rows[0].iteration == 0:
                initial_fitness = rows[0].fitness
            _write_rows(writer, rows)
            handle.flush()
            done = rows[-1].iteration
            if page is not None:
                page.update(
                    iteration=done,
                    total=annealer.max_iterations,
                    temperature=rows[-1].temperature,
                    fitness=annealer.f,
                    best_fitness=annealer.fbest,
                )
            bar.update(done - bar.n)
            bar.set_postfix(
                T=f"{rows[-1].temperature:.4f}",
                fitness=f"{annealer.f:.3f}",
                best=f"{annealer.fbest:.3f}",
                diverged=diverged,
                refresh=False,
            )
            if done - last_saved >= settings.save_every:
                checkpoint()
                last_saved = done
            if live_dir is not None and done - last_live >= settings.live_every:
                refresh_live()
                last_live = done
    bar.close()
    engine.close()
    if viewer is not None:
        viewer.close()
    if live_dir is not None and last_live != annealer.iteration:
        refresh_live()
    if page is not None:
        page.update(done=True)
        page.close()
    checkpoint()
    _try_plot(out)
    return RunSummary(
        result=annealer.result(),
        initial_fitness=initial_fitness,
        diverged=diverged,
        wall_seconds=time.monotonic() - started,
        out=out,
        animated=viewer.shown if viewer is not None else 0,
    )


def _open_log(path: Path, keep_rows: int) -> Any:
    """anneal.csv for writing: new, or (resuming) cut back to its header + ``keep_rows``."""
    if keep_rows == 0:
        return open(path, "w", newline="", encoding="utf-8")
    with open(path, "rb+") as raw:
        for _ in range(keep_rows + 1):  # the header, then the rows the checkpoint covers
            if not raw.readline():
                raise ConfigError(f"{path}: shorter than its checkpoint; the run cannot resume")
        raw.truncate(raw.tell())
    return open(path, "a", newline="", encoding="utf-8")


def _write_live(live_dir: Path, out: Path, policy: Any) -> None:
    """Refresh live_dir/anneal.png and best.mp4 (2 s of the best so far, offscreen)."""
    live_dir = Path(live_dir)
    live_dir.mkdir(parents=True, exist_ok=True)
    save_policy(policy, live_dir / "best_policy.json")
    try:
        from sim2real.viz.playback import Playback
        from sim2real.viz.plots import plot_anneal
    except ImportError:
        print("--live needs the viz extra: pip install 'sim2real[viz]'", file=sys.stderr)
        return
    plot_anneal(out / "anneal.csv", live_dir / "anneal.png")
    clip = live_dir / "best.mp4"
    partial = live_dir / ".best.partial.mp4"
    Playback(live_dir / "best_policy.json").record(partial, 2.0, 320, 240)
    partial.replace(clip)  # a viewer never sees a half-written clip


def _try_plot(out: Path) -> None:
    try:
        from sim2real.viz.plots import plot_anneal
    except ImportError:
        print(
            "anneal.png skipped: matplotlib is not installed (pip install 'sim2real[viz]'); "
            f"draw it later with `sim2real plot {out}`",
            file=sys.stderr,
        )
        return
    plot_anneal(out / "anneal.csv", out / "anneal.png")
