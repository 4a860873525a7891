"""What every sim2real environment is built from: the character, its copies, its starts.

Shared by ``Sim2RealEnv`` and ``Sim2RealVectorEnv`` so that both build the character
exactly as annealing and ``evaluate`` do (sim/character.py ``load_character``), and
draw starts as ``evaluate`` draws its trials.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim2real.envs.episodes import BatchEpisodes
from sim2real.errors import ConfigError
from sim2real.sim.character import Character, load_character
from sim2real.sim.evaluate import trial_start
from sim2real.sim.randomize import Variants, draw_variants
from sim2real.sim.servo import ServoDeviation, load_servo_params
from sim2real.sim.start import StartOffsets
from sim2real.sim.terrain import check_terrain

ServoParams = ServoDeviation | Path | str | None


def build_character(
    model: str | Path,
    terrain: str = "flat",
    terrain_seed: int = 0,
    servo_params: ServoParams = None,
    randomize: bool = False,
    randomize_seed: int = 0,
) -> tuple[Character, Variants | None]:
    """The character of ``model`` (a bundled name or a model folder) and its randomized
    copies (the task.toml's ``[randomize]``, drawn as ``anneal --randomize --seed
    randomize_seed`` draws them), or None without ``randomize``.

    Args:
        servo_params: a servo-parameter file (``sysid``'s servo_fit.toml) or a
            ServoDeviation: the servos differ from the model's as it says.
    """
    check_terrain(terrain)
    deviation = (
        load_servo_params(servo_params) if isinstance(servo_params, str | Path) else servo_params
    )
    character = load_character(model, terrain, terrain_seed, deviation)
    if not randomize:
        return character, None
    config = character.config.randomize
    if config is None:
        raise ConfigError(
            f"{character.config.path}: randomize=True, but the task.toml has no [randomize] "
            "section; add one (see models/spider/task.toml) or leave randomize off"
        )
    return character, draw_variants(config, randomize_seed, character.config.control_dt)


def draw_start(
    character: Character,
    rng: np.random.Generator,
    n: int,
    speed_range: tuple[float, float] | None = None,
) -> tuple[np.ndarray, StartOffsets]:
    """n starts as ``evaluate`` draws its trials (uniform joint noise of ``[evaluate]
    init_noise_rad``, heading, lean and speed where the task.toml sets them), from ``rng``;
    ``speed_range`` [m/s] (low, high), when given, replaces the task's start speeds."""
    cfg = character.config
    joints = len(character.scene.joint_names)
    noise = rng.uniform(-1.0, 1.0, (n, joints)) * cfg.init_noise_rad
    yaw = rng.uniform(-1.0, 1.0, n) * cfg.start_heading_rad
    roll = rng.uniform(-1.0, 1.0, n) * cfg.start_lean_rad
    speeds = cfg.start_speed if speed_range is None else speed_range
    speed = np.full(n, np.nan) if speeds is None else rng.uniform(*speeds, n)
    return noise, StartOffsets(yaw, roll, speed)


def reset_options(
    character: Character, options: dict | None, rng: np.random.Generator, n: int
) -> tuple[np.ndarray, StartOffsets]:
    """The starts of ``n`` episodes: ``options={"trial": (seed, i)}`` is trial i of
    ``sim2real evaluate --seed seed`` (its noise and start, exactly); for a vector env
    ``(seed, [i0, i1, ...])``, one trial per sub-environment; otherwise drawn from ``rng``."""
    if not options or "trial" not in options:
        return draw_start(character, rng, n)
    seed, trials = options["trial"]
    trials = np.atleast_1d(trials).astype(int)
    if len(trials) != n:
        raise ConfigError(f"options trial: {len(trials)} trial(s) for {n} episode(s)")
    starts = [trial_start(character, int(seed), int(i)) for i in trials]
    noise = np.stack([s[0] for s in starts])
    offsets = StartOffsets(
        *(np.concatenate([getattr(s[1], key) for s in starts]) for key in ("yaw", "roll", "speed"))
    )
    return noise, offsets


def start_episodes(
    episodes: BatchEpisodes,
    variants: Variants | None,
    ids: np.ndarray,
    options: dict | None,
    rng: np.random.Generator,
) -> np.ndarray:
    """Reset simulations ``ids`` of ``episodes``: starts from ``reset_options``, then, with
    ``variants``, a ``[randomize]`` copy each, both drawn from ``rng`` in that order; their
    (len(ids), n_obs) observations."""
    noise, start = reset_options(episodes.character, options, rng, len(ids))
    copies = None if variants is None else rng.integers(0, variants.copies, len(ids))
    return episodes.reset(ids, noise, start, copies)
