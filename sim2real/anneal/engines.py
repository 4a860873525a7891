"""Where the candidates of an iteration are simulated: local threads, or Ray workers.

An engine turns a batch of candidates (B, n_params) into their fitness (B,): each
candidate rides the run's training starts (``[anneal] episodes_per_candidate``,
sim/start.py) and scores their mean. Every episode is its own simulation and
MuJoCo's batches give the same result whatever the grouping and thread count, so
both engines return the same numbers for the same candidates.

- ``LocalEngine``: one ``mujoco.batch`` call over all threads of this machine.
- ``RayEngine``: the batch split over Ray actors (``pip install 'sim2real[ray]'``),
  each holding its own copy of the character; on one machine or a cluster
  (``--address``). Workers load the character by name, so a bundled character or a
  model folder at the same path on every node.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from sim2real.anneal.settings import controller_overrides, servo_fit
from sim2real.config import RandomizeConfig
from sim2real.errors import ConfigError
from sim2real.sim.character import Character, load_character, make_runner
from sim2real.sim.randomize import Variants, around_fit, draw_variants
from sim2real.sim.scene import load_scene
from sim2real.sim.servo import ServoDeviation, ServoUncertainty, deviate_model
from sim2real.sim.start import StartOffsets, training_starts

ENGINES = ("local", "ray")


class Engine(Protocol):
    def evaluate(self, candidates: np.ndarray) -> tuple[np.ndarray, int]:
        """(fitness (B,), number of diverged episodes) of B candidates."""
        ...

    def close(self) -> None: ...


class LocalEngine:
    """Simulate up to ``n_candidates`` candidates per call on this machine's threads.

    Args:
        randomize: evaluate each candidate on the task's ``[randomize]`` copies too
            (sim/randomize.py): its fitness is, over the copies, the mean, the worst or
            the mean less the spread (``[randomize] score``) of its mean over the starts.
        servo, uncertainty: the servos ``character`` was loaded with (``anneal
            --servo-params``) and their fit's uncertainty: with ``randomize``, the copies'
            servo ranges spread around the fit (``around_fit``).
    """

    def __init__(
        self,
        character: Character,
        n_candidates: int,
        seconds: float,
        seed: int,
        threads: int = 0,
        randomize: bool = False,
        servo: ServoDeviation | None = None,
        uncertainty: ServoUncertainty | None = None,
    ) -> None:
        self.seconds = seconds
        self.starts: StartOffsets | None = training_starts(character.config.anneal, seed)
        self.n_starts = 1 if self.starts is None else len(self.starts.yaw)
        self.variants = run_variants(character, seed, servo, uncertainty) if randomize else None
        self.n_copies = 1 if self.variants is None else self.variants.copies
        self.randomize_score = "mean" if self.variants is None else character.config.randomize.score
        per_candidate = self.n_starts * self.n_copies
        self.runner = make_runner(character, n_candidates * per_candidate, threads)
        if self.variants is not None:
            self.runner.randomize(self.variants, terrain_models(character, self.variants, servo))

    def evaluate(self, candidates: np.ndarray) -> tuple[np.ndarray, int]:
        per = self.n_starts * self.n_copies
        params = np.repeat(candidates, per, axis=0)
        start = None
        if self.starts is not None:  # episode j of a candidate: start j // copies
            start = self.starts.take(np.arange(len(params)) // self.n_copies % self.n_starts)
        score = self.runner.run(params, self.seconds, start=start).score
        fitness = score.fitness.reshape(-1, per)
        diverged = int(score.diverged.sum())
        if self.randomize_score == "mean":
            return fitness.mean(axis=1), diverged
        # episode j of a candidate: copy j % copies, start j // copies
        per_copy = fitness.reshape(-1, self.n_starts, self.n_copies).mean(axis=1)
        worst = per_copy.min(axis=1)
        if self.randomize_score == "worst":
            return worst, diverged
        return per_copy.mean(axis=1) - (per_copy.max(axis=1) - worst), diverged

    def close(self) -> None:
        pass


def run_variants(
    character: Character,
    seed: int,
    servo: ServoDeviation | None = None,
    uncertainty: ServoUncertainty | None = None,
) -> Variants:
    """The randomized copies of a run of ``character`` with ``seed``, drawn from
    ``randomize_config``'s ranges."""
    config = randomize_config(character, servo, uncertainty)
    return draw_variants(config, seed, character.config.control_dt, character.terrain_seed)


def randomize_config(
    character: Character,
    servo: ServoDeviation | None = None,
    uncertainty: ServoUncertainty | None = None,
) -> RandomizeConfig:
    """The ranges a run's copies come from: the task's ``[randomize]``, or, with a fit and
    its uncertainty (``servo``, ``uncertainty``: sysid's servo_fit.toml), ``around_fit``'s."""
    config = character.config.randomize
    if config is None:
        raise ConfigError(
            f"--randomize: {character.config.path} has no [randomize] section; add one "
            "(copies, mass_scale, friction_scale, kp_scale, joint_friction_scale, "
            "latency_steps: see models/spider/task.toml)"
        )
    if servo is not None and uncertainty is not None:
        config = around_fit(config, servo, uncertainty)
    return config


def terrain_models(
    character: Character, variants: Variants, servo: ServoDeviation | None = None
) -> list | None:
    """One model per copy when the copies ride their own terrain layouts, else None."""
    if character.terrain == "flat" or len(set(variants.terrain_seed.tolist())) == 1:
        return None
    models = [
        load_scene(character.config, character.terrain, int(seed)).model
        for seed in variants.terrain_seed
    ]
    if servo is not None:
        for model in models:
            deviate_model(model, servo)
    return models


class RayEngine:
    """Spread each batch of candidates over ``workers`` Ray actors.

    Args:
        character, terrain, terrain_seed: what each worker loads.
        address: a running cluster's address; None starts (or joins) a local Ray.
    """

    def __init__(
        self,
        character: str,
        terrain: str,
        terrain_seed: int,
        n_candidates: int,
        seconds: float,
        seed: int,
        workers: int | None = None,
        address: str | None = None,
        randomize: bool = False,
        servo_params: str | None = None,
        effort_penalty: float | None = None,
        effort_free: float | None = None,
        anneal_frequency: bool = False,
        amplitude_limit: float | None = None,
        copies: int | None = None,
        control_dt: float | None = None,
    ) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ConfigError(
                "--engine ray needs Ray: pip install 'sim2real[ray]' (or use --engine local)"
            ) from exc
        self.ray = ray
        if not ray.is_initialized():
            ray.init(address=address, include_dashboard=False, log_to_driver=False)
        available = int(ray.cluster_resources().get("CPU", 1))
        n_workers = max(1, min(n_candidates, workers or available))
        chunk = -(-n_candidates // n_workers)
        actor = ray.remote(num_cpus=1)(_RayRider)
        self.actors = [
            actor.remote(
                character,
                terrain,
                terrain_seed,
                chunk,
                seconds,
                seed,
                randomize,
                servo_params,
                effort_penalty,
                effort_free,
                anneal_frequency,
                amplitude_limit,
                copies,
                control_dt,
            )
            for _ in range(n_workers)
        ]
        self.chunk = chunk

    def evaluate(self, candidates: np.ndarray) -> tuple[np.ndarray, int]:
        parts = [candidates[i : i + self.chunk] for i in range(0, len(candidates), self.chunk)]
        futures = [
            actor.evaluate.remote(part) for actor, part in zip(self.actors, parts, strict=False)
        ]
        results = self.ray.get(futures)
        fitness = np.concatenate([f for f, _ in results])
        return fitness, sum(d for _, d in results)

    def close(self) -> None:
        for actor in self.actors:
            self.ray.kill(actor)


class _RayRider:
    """A Ray actor: the character and a one-thread LocalEngine of its own.

    ``servo_params``: the run's servo-parameter file, read on the worker (same path on
    every node, like a model folder).
    """

    def __init__(
        self,
        character: str,
        terrain: str,
        terrain_seed: int,
        n_candidates: int,
        seconds: float,
        seed: int,
        randomize: bool,
        servo_params: str | None = None,
        effort_penalty: float | None = None,
        effort_free: float | None = None,
        anneal_frequency: bool = False,
        amplitude_limit: float | None = None,
        copies: int | None = None,
        control_dt: float | None = None,
    ) -> None:
        servo, uncertainty = servo_fit(servo_params)
        loaded = load_character(
            character,
            terrain,
            terrain_seed,
            servo,
            effort_penalty,
            effort_free,
            controller_overrides(anneal_frequency, amplitude_limit),
            copies,
            control_dt,
        )
        self.engine = LocalEngine(
            loaded, n_candidates, seconds, seed, 1, randomize, servo, uncertainty
        )

    def evaluate(self, candidates: np.ndarray) -> tuple[np.ndarray, int]:
        return self.engine.evaluate(candidates)


def make_engine(
    kind: str,
    character: Character,
    settings: Any,
    n_candidates: int,
    seconds: float,
) -> Engine:
    """The engine ``kind`` for a run's ``settings`` (anneal/settings.py AnnealSettings)."""
    if kind == "local":
        servo, uncertainty = servo_fit(settings.servo_params)
        return LocalEngine(
            character,
            n_candidates,
            seconds,
            settings.seed,
            settings.threads,
            settings.randomize,
            servo,
            uncertainty,
        )
    if kind == "ray":
        return RayEngine(
            settings.character,
            settings.terrain,
            settings.terrain_seed,
            n_candidates,
            seconds,
            settings.seed,
            address=settings.ray_address,
            randomize=settings.randomize,
            servo_params=settings.servo_params,
            effort_penalty=settings.effort_penalty,
            effort_free=settings.effort_free,
            anneal_frequency=settings.anneal_frequency,
            amplitude_limit=settings.amplitude_limit,
            copies=settings.copies,
            control_dt=settings.control_dt,
        )
    raise ConfigError(f"--engine {kind!r}: valid engines are {', '.join(ENGINES)}")
