"""A run's settings, its output folder, and the schedule and optimizer they make.

``AnnealSettings`` holds everything a run (anneal/run.py) and its observers need and is
saved in every checkpoint, so ``sim2real anneal --resume DIR`` rebuilds the same run.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim2real.errors import ConfigError
from sim2real.optim import CMAES, AdaptiveAnnealer, Annealer, ChainSet, Schedule, StepAdaptation
from sim2real.optim.cmaes import SIGMA0
from sim2real.sim.character import Character
from sim2real.sim.servo import ServoDeviation, ServoUncertainty


@dataclass(frozen=True)
class AnnealSettings:
    """One run's settings. ``None`` means: take it from the character's task.toml.

    Attributes:
        candidates: candidates simulated at once (look-ahead, see Annealer); the
            result does not depend on it.
        threads: MuJoCo worker threads (0: all CPUs).
        save_every: iterations between checkpoints (policy.json, checkpoint.json).
        save_every_seconds: a checkpoint also once this much wall time [s] has passed
            since the last one, so a killed run loses at most that much.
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
        servo_params: a servo-parameter file (sysid's servo_fit.toml): train on servos
            that differ from the model as it says; with ``randomize`` and an
            ``[uncertainty]`` table in it, the servo ranges spread around the fit.
        init_policy: a policy.json of this character to start from (fine-tuning;
            pair it with a cool ``t_initial``); None: the controller's initial draw.
        effort_penalty: replaces the task's ``[fitness] effort_penalty`` (fitness lost per
            unit of each servo's mean squared load above ``effort_free``); None: the task's.
        effort_free: replaces ``[fitness] effort_free`` (the effort that costs nothing).
        anneal_frequency: anneal an FDC's base frequency too (``[controller]
            anneal_frequency``, within its frequency_range_hz), whatever the task says.
        amplitude_limit: replaces an FDC's ``[controller] amplitude_limit`` (each
            amplitude's bound as a fraction of its joint's range); None: the task's.
        optimizer: "anneal" (the paper's, the default), "adaptive" (its chain with step
            sizes that adapt per group, optim/adaptive.py) or "cma" (CMA-ES, optim/cmaes.py:
            ``iterations`` then counts generations of ``popsize`` candidates; by default
            as many generations as the schedule's iterations make candidates).
        sigma0: CMA-ES's initial step size, a fraction of each bound's width; None: 0.25.
        copies: with ``randomize``, replaces the task's ``[randomize] copies``; None: keep it.
        control_dt: replaces the task's control period [s]; None: keep it.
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
    save_every_seconds: float = 60.0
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
    servo_params: str | None = None
    init_policy: str | None = None
    effort_penalty: float | None = None
    effort_free: float | None = None
    anneal_frequency: bool = False
    amplitude_limit: float | None = None
    optimizer: str = "anneal"
    popsize: int = 16
    step_floor: float | None = None
    sigma0: float | None = None
    copies: int | None = None
    control_dt: float | None = None


OPTIMIZERS = ("anneal", "adaptive", "cma")


def controller_overrides(
    anneal_frequency: bool, amplitude_limit: float | None = None
) -> dict[str, Any]:
    """The ``[controller]`` settings a run replaces (``load_character``'s overrides)."""
    overrides: dict[str, Any] = {"anneal_frequency": True} if anneal_frequency else {}
    if amplitude_limit is not None:
        overrides["amplitude_limit"] = amplitude_limit
    return overrides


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
) -> Annealer | ChainSet | CMAES:
    """One chain (the paper's) or ``settings.chains`` in lockstep, from the run's seed;
    or, with ``optimizer`` "adaptive", the single chain with step factors per parameter
    group (optim/adaptive.py); or, with "cma", CMA-ES from the single chain's start.

    The single chain starts from ``default_rng([seed, 0])``, chain k of several from
    ``default_rng([seed, 0, k])``.
    """
    space, step_k = character.controller.space, step_constants(character)
    controller, seed = character.controller, settings.seed
    init = None
    if settings.init_policy is not None:
        init = initial_policy_params(character, settings.init_policy)
    if settings.optimizer not in OPTIMIZERS:
        raise ConfigError(
            f"--optimizer {settings.optimizer!r}: valid optimizers are {', '.join(OPTIMIZERS)}"
        )
    if settings.optimizer == "cma":
        if settings.chains > 1:
            raise ConfigError("--optimizer cma: --chains is the annealer's; drop it")
        x0 = controller.initial_params(np.random.default_rng([seed, 0])) if init is None else init
        popsize = int(settings.popsize)
        generations = settings.iterations or -(-schedule.n_iterations // popsize)
        try:
            sigma0 = SIGMA0 if settings.sigma0 is None else float(settings.sigma0)
            return CMAES(space, x0, seed, generations, popsize, sigma0)
        except ValueError as exc:
            raise ConfigError(f"--optimizer cma: {exc}") from exc
    if settings.chains <= 1:
        x0 = controller.initial_params(np.random.default_rng([seed, 0])) if init is None else init
        if settings.optimizer == "adaptive":
            adaptation = _adaptation(settings)
            return AdaptiveAnnealer(
                space, step_k, schedule, seed, x0, settings.iterations, adaptation
            )
        return Annealer(space, step_k, schedule, seed, x0, settings.iterations)
    rngs = [np.random.default_rng([seed, 0, k]) for k in range(settings.chains)]
    if init is None:
        x0s = np.stack([controller.initial_params(rng) for rng in rngs])
    else:
        x0s = np.repeat(init[None], settings.chains, axis=0)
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
            adaptation=_adaptation(settings) if settings.optimizer == "adaptive" else None,
        )
    except ValueError as exc:
        raise ConfigError(f"--chains/--scheme: {exc}") from exc


def _adaptation(settings: AnnealSettings) -> StepAdaptation:
    """The step adaptation of ``--optimizer adaptive`` (``--step-floor``: its factors'
    lower bound)."""
    if settings.step_floor is None:
        return StepAdaptation()
    try:
        return StepAdaptation(min_factor=settings.step_floor)
    except ValueError as exc:
        raise ConfigError(f"--step-floor {settings.step_floor}: {exc}") from exc


def initial_policy_params(character: Character, init_policy: Path | str) -> np.ndarray:
    """The parameters of the policy file ``init_policy`` (``--init``), checked against
    ``character``."""
    from sim2real.errors import PolicyMismatchError
    from sim2real.policy.policy_file import load_policy
    from sim2real.sim.character import policy_params

    path = Path(init_policy)
    try:
        return policy_params(character, load_policy(path), path, settable_may_differ=True)
    except PolicyMismatchError as exc:
        hint = ""
        if "controller is fixed" in str(exc):
            hint = "; its frequency was annealed: add --anneal-frequency"
        raise ConfigError(f"--init: {exc}{hint}") from exc


def servo_fit(
    servo_params: Path | str | None,
) -> tuple[ServoDeviation | None, ServoUncertainty | None]:
    """(the deviation of the servo-parameter file ``servo_params``, its uncertainty or
    None); (None, None) without a file."""
    if servo_params is None:
        return None, None
    from sim2real.sim.servo import load_servo_params, load_servo_uncertainty

    return load_servo_params(servo_params), load_servo_uncertainty(servo_params)


def step_constants(character: Character) -> np.ndarray:
    """k per parameter, from the task's ``[anneal.step]`` table, by parameter group."""
    step = character.config.anneal.step
    return np.array([step[group] for group in character.controller.space.groups])
