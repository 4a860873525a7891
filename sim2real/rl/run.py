"""``sim2real ppo``'s run: fine-tune an MLP policy by PPO on many terrain layouts at once.

Every ``checkpoint_every`` iterations (and after the last) the run writes DIR/policy.json
(the actor's mean: the deterministic policy), scores it with ``evaluate``'s trials on
the validation layouts (``validate_seed`` on, layouts training never rides), rewrites
DIR/ppo.csv with that row added and saves its checkpoint (rl/checkpoint.py); then every
simulation starts a new episode. So a run resumed from a checkpoint goes on exactly as
one never stopped, and the policy of the checkpoint after N iterations is the one the
same command with ``--iterations N`` ends with. A stop request (Ctrl-C, SIGTERM,
SIGHUP) abandons the iteration in flight and leaves the last checkpoint: at most
``checkpoint_every`` iterations are redone. The progress figures (ppo.csv's ``fell``,
``time_up_s``, ``path_m``) are of the last 200 episodes that ended, by a fall or at
their full length; the episodes a checkpoint cuts short are not among them, so they
lean toward the short rides (the validation columns do not). With ``average_from``, each
checkpoint from that iteration on also adds the network to a running mean (rl/average.py),
writes it as DIR/policy_mean.json and validates it on the same layouts (ppo.csv's
``mean_*`` columns); the run itself goes on as it would without.
"""

from __future__ import annotations

import csv
import io
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from sim2real.anneal.interrupt import StopRequest
from sim2real.policy.policy_file import atomic_write_text
from sim2real.rl.checkpoint import load_checkpoint, save_checkpoint
from sim2real.rl.learner import Learner
from sim2real.rl.rollouts import RECENT, Rollouts
from sim2real.rl.settings import PpoSettings, PpoSummary
from sim2real.sim.evaluate import evaluate_policy

MEAN_POLICY = "policy_mean.json"  # the running mean of the checkpoints' networks

CSV_COLUMNS = (
    "iteration",
    "episodes",
    "fell",
    "time_up_s",
    "path_m",
    "std",
    "kl",
    "clipped",
    "value_loss",
    "validation_distance_m",
    "validation_up",
    "validation_trials",
    "seconds",
    "mean_of",
    "mean_validation_distance_m",
    "mean_validation_up",
)


def describe(progress: dict[str, float]) -> str:
    """The progress figures in words."""
    if np.isnan(progress["fell"]):
        return "no episode has ended yet"
    return (
        f"last {RECENT} episodes {progress['fell'] * 100:.0f} % fell, up "
        f"{progress['time_up_s']:.2f} s, {progress['path_m']:.1f} m"
    )


def csv_lines_upto(path: Path, iteration: int) -> list[str]:
    """ppo.csv's header and rows up to ``iteration`` (a resumed run redoes the rest)."""
    if not path.is_file():
        return [",".join(CSV_COLUMNS)]
    lines = path.read_text(encoding="utf-8").splitlines()
    kept = [line for line in lines[1:] if line.split(",")[0].isdigit()]
    return [",".join(CSV_COLUMNS), *(line for line in kept if int(line.split(",")[0]) <= iteration)]


def run_ppo(
    settings: PpoSettings,
    stop: StopRequest | None = None,
    resume: dict[str, Any] | None = None,
    say: Callable[[str], None] = print,
    each_iteration: bool = True,
    on_checkpoint: Callable[[Path], None] | None = None,
) -> PpoSummary:
    """Run (or, with ``resume``, the data ``read_checkpoint`` read, go on with) a PPO
    fine-tune; ``say`` gets a line at each checkpoint and, with ``each_iteration``, each
    iteration; ``on_checkpoint(ppo.csv)`` runs after each checkpoint (the CLI's plot)."""
    stop = stop or StopRequest()
    out = Path(settings.out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(settings.seed)
    learner = Learner(settings, rng)
    rollouts = Rollouts(learner, rng)
    csv_path = out / "ppo.csv"
    iteration, before = 0, 0.0  # iterations done, seconds they took
    if resume is not None:
        iteration = load_checkpoint(resume, learner, rollouts, rng)
        before = float(resume.get("seconds", 0.0))
    lines = csv_lines_upto(csv_path, iteration) if resume is not None else [",".join(CSV_COLUMNS)]
    validation: tuple[float | None, int | None] = (None, None)
    saved = iteration  # the iteration of the last checkpoint
    started = time.monotonic() - before
    stats: dict[str, float] = {}
    progress: dict[str, float] = {}

    def validate(path: Path) -> tuple[float, int]:
        e = evaluate_policy(
            path,
            settings.terrain,
            settings.validate_trials,
            settings.validate_seed,
            threads=settings.threads,
        )
        return float(np.mean(e.distance)), int(np.sum(~(e.fell | e.diverged)))

    def checkpoint() -> None:
        nonlocal validation, saved
        validation = validate(learner.write_policy(out / "policy.json", iteration))
        up = validation[1]
        averaging = settings.average_from is not None and iteration >= settings.average_from
        mean_validation = None
        if averaging:
            learner.mean.add(learner.actor.layers, iteration)
            mean_validation = validate(
                learner.write_policy(out / MEAN_POLICY, iteration, averaged=True)
            )
        row = {
            "iteration": iteration,
            "episodes": rollouts.episode_count,
            **{k: round(v, 4) for k, v in progress.items()},
            "std": round(float(np.exp(learner.log_std).mean()), 4),
            **{k: round(v, 6) for k, v in stats.items()},
            "validation_distance_m": round(validation[0], 3),
            "validation_up": up,
            "validation_trials": settings.validate_trials,
            "seconds": round(time.monotonic() - started, 1),
        }
        if mean_validation is not None:
            row["mean_of"] = learner.mean.count
            row["mean_validation_distance_m"] = round(mean_validation[0], 3)
            row["mean_validation_up"] = mean_validation[1]
        buffer = io.StringIO()
        csv.DictWriter(buffer, CSV_COLUMNS, restval="", lineterminator="\n").writerow(row)
        lines.append(buffer.getvalue().rstrip("\n"))
        atomic_write_text(csv_path, "\n".join(lines) + "\n")
        save_checkpoint(out, learner, rollouts, iteration, rng, time.monotonic() - started)
        saved = iteration
        if on_checkpoint is not None:
            on_checkpoint(csv_path)
        of_mean = (
            f"; the mean of {learner.mean.count} checkpoint"
            f"{'' if learner.mean.count == 1 else 's'} {mean_validation[0]:.1f} m, "
            f"{mean_validation[1]} without a fall"
            if mean_validation is not None
            else ""
        )
        say(
            f"iteration {iteration}: validation {validation[0]:.1f} m, {up} of "
            f"{settings.validate_trials} without a fall{of_mean}; checkpoint saved in {out}"
        )

    if resume is None:
        checkpoint()  # the start, scored as the run will score its steps
    rollouts.start_all()
    while iteration < settings.iterations and not stop.requested:
        batch, progress = rollouts.collect()
        if stop.requested:  # abandoned: the last checkpoint stands
            break
        stats = learner.update(batch, iteration)
        iteration += 1
        if each_iteration:
            say(
                f"iteration {iteration}/{settings.iterations}: {describe(progress)}; "
                f"std {np.exp(learner.log_std).mean():.3f}"
            )
        if iteration % settings.checkpoint_every == 0 or iteration == settings.iterations:
            checkpoint()
            rollouts.start_all()
    stopped = stop.requested and saved < settings.iterations  # a stop in the last validation
    return PpoSummary(saved, validation[0], validation[1], stopped)  # is no stop
