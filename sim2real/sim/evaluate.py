"""``sim2real evaluate``: run a policy for some trials and report distances and falls.

Trial i of seed S is held out from training in every way the task allows:

- it starts from the home keyframe with uniform joint noise of ``[evaluate]
  init_noise_rad``, drawn from ``default_rng([S, i])``;
- its start is turned by a heading in ±``heading_deg``, leaned by ±``lean_deg`` and
  given a speed drawn from ``speed`` (each only if the task.toml sets it), drawn from
  ``default_rng([S, i, 1])``;
- on a terrain other than flat it gets its own ground, laid out from seed ``S + i``.

Effort: each trial's hottest servo's mean squared load (``EpisodeScore.effort``). With
the rig file bundled for the character (hardware/spider_rig.toml for the spider), its
servo model and supply voltage turn the mean effort into the Present Temperature that
servo would settle at (``steady_temperature_c``, servos/response.py's thermal model): a
gait above the rig's ``[health] max_temperature_c`` there cannot walk for long.

An ONNX policy (``sim2real export``'s, or one trained elsewhere and given sim2real's
metadata by ``sim2real wrap-onnx``) runs through onnxruntime each control step, on the
observations its metadata names (sim/observations.py).

``passive=True`` replaces the policy's controller by one that holds every joint at
its home angle: the baseline that shows what the controller itself achieves.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim2real.characters import character_dir
from sim2real.controllers.base import Controller
from sim2real.controllers.hold import HoldController
from sim2real.errors import ConfigError
from sim2real.policy.onnx_policy import OnnxPolicy
from sim2real.policy.policy_file import PolicyFile, load_policy
from sim2real.rig import default_rig_path, load_rig
from sim2real.servos.response import steady_temperature_c
from sim2real.sim.character import (
    Character,
    load_character,
    load_policy_character,
    make_runner,
    policy_params,
)
from sim2real.sim.numerics import numerics
from sim2real.sim.onnx_run import OnnxController, onnx_character
from sim2real.sim.scene import load_scene
from sim2real.sim.servo import deviate_model, load_servo_params
from sim2real.sim.start import StartOffsets
from sim2real.sim.terrain import check_terrain
from sim2real.sim.trial_stats import standard_error, wilson_interval


@dataclass(frozen=True)
class Evaluation:
    """Per-trial results of one policy (or of the passive baseline)."""

    character: str
    terrain: str
    seconds: float
    seeds: list[int]
    passive: bool
    servo: dict[str, float] | None
    distance: np.ndarray
    lateral: np.ndarray
    fitness: np.ndarray
    fell: np.ndarray
    diverged: np.ndarray
    time: np.ndarray
    effort: np.ndarray | None = None
    steady_temperature_c: float | None = None

    def summary(self) -> dict[str, Any]:
        """The JSON object ``evaluate --json`` prints. ``distance_se_m``: the standard
        error of the mean distance; ``trials_up``: the trials that lasted the whole episode
        (no fall, no divergence), with the 95 % Wilson interval of that fraction
        (sim/trial_stats.py); ``numerics``: the versions and CPU features the rides were
        computed with (sim/numerics.py: another CPU or numpy redraws chaotic rides)."""
        trials_up = int(np.sum(~(self.fell | self.diverged)))
        low, high = wilson_interval(trials_up, len(self.distance))
        return {
            "character": self.character,
            "controller": "passive" if self.passive else "policy",
            "terrain": self.terrain,
            "trials": len(self.distance),
            "seconds": self.seconds,
            "seeds": self.seeds,
            "servo_params": self.servo,
            "distance_mean_m": float(np.mean(self.distance)),
            "distance_min_m": float(np.min(self.distance)),
            "distance_max_m": float(np.max(self.distance)),
            "distance_se_m": standard_error(self.distance),
            "lateral_mean_m": float(np.mean(self.lateral)),
            "fitness_mean": float(np.mean(self.fitness)),
            "falls": int(np.sum(self.fell)),
            "diverged": int(np.sum(self.diverged)),
            "trials_up": trials_up,
            "trials_up_interval": [low, high],
            "time_mean_s": float(np.mean(self.time)),
            "effort_mean": None if self.effort is None else float(np.mean(self.effort)),
            "effort_max": None if self.effort is None else float(np.max(self.effort)),
            "steady_temperature_c": _finite(self.steady_temperature_c),
            "distance_m": [float(d) for d in self.distance],
            "time_s": [float(t) for t in self.time],
            "numerics": numerics(),
        }


def _finite(value: float | None) -> float | None:
    """JSON has no inf: a temperature that never settles is null."""
    return None if value is None or not math.isfinite(value) else float(value)


def rig_steady_temperature(character: str, effort: float) -> float | None:
    """The steady Present Temperature [°C] of the bundled rig's servos at ``effort``;
    None when no bundled rig plays ``character``."""
    try:
        rig = load_rig(default_rig_path())
    except ConfigError:
        return None
    if rig.character != character:
        return None
    return steady_temperature_c(rig.joints[0].model.spec, rig.supply_voltage_v, effort)


def start_offsets(character: Character, trials: int, seed: int) -> StartOffsets:
    """Each trial's heading, lean and speed at the start (see the module docstring)."""
    cfg = character.config
    yaw, roll, speed = np.zeros(trials), np.zeros(trials), np.full(trials, np.nan)
    for i in range(trials):
        rng = np.random.default_rng([seed, i, 1])
        yaw[i] = rng.uniform(-1.0, 1.0) * cfg.start_heading_rad
        roll[i] = rng.uniform(-1.0, 1.0) * cfg.start_lean_rad
        if cfg.start_speed is not None:
            speed[i] = rng.uniform(*cfg.start_speed)
    return StartOffsets(yaw, roll, speed)


def trial_noise(character: Character, seed: int, i: int) -> np.ndarray:
    """Trial i's joint noise [rad] (J,): uniform in ±``[evaluate] init_noise_rad``."""
    n_joints = len(character.scene.joint_names)
    rng = np.random.default_rng([seed, i])
    return rng.uniform(-1, 1, n_joints) * character.config.init_noise_rad


def trial_start(character: Character, seed: int, i: int) -> tuple[np.ndarray, StartOffsets]:
    """Trial i of seed ``seed``: its joint noise (J,) [rad] and its start (one episode),
    exactly as ``evaluate_policy`` runs it (sim2real.envs' ``options={"trial": ...}``)."""
    return trial_noise(character, seed, i), start_offsets(character, i + 1, seed).take([i])


def _load(
    name: str | Path,
    policy: PolicyFile | OnnxPolicy | None,
    terrain: str,
    seed: int,
    source: Path | str | None = None,
) -> Character:
    """The character ``policy`` runs on (with its own controller settings), or ``name``'s;
    ``source``, the policy's file, is named in errors."""
    if policy is None:
        return load_character(name, terrain, seed)
    if isinstance(policy, OnnxPolicy):
        return onnx_character(policy, terrain, seed)
    return load_policy_character(policy, terrain, seed, source=source)


#: trials on layouts of their own that share one batch (bounds the models held at once)
LAYOUTS_PER_BATCH = 32


def _trial_groups(
    flat: Character,
    name: str | Path,
    policy: PolicyFile | OnnxPolicy | None,
    terrain: str,
    seeds: list[int],
) -> list[tuple[Character, list[int], list[Any]]]:
    """The trials in batches: (the character of the batch's first trial, its trial
    indices, the MjModel each of those trials rides). On ``flat`` every trial rides one
    model; on a seeded terrain trial i rides layout ``seeds[i]``, up to
    ``LAYOUTS_PER_BATCH`` layouts to a batch, each simulation on its own model (the
    other layouts' scenes loaded as ``anneal --randomize`` loads its copies', engines.py
    ``terrain_models``): a ride comes out the same, bit for bit, as alone
    (tests/sim/test_evaluate_batches.py), at less Python overhead per control step."""
    if terrain == "flat":
        return [(flat, list(range(len(seeds))), [flat.scene.model])]
    groups = []
    for first in range(0, len(seeds), LAYOUTS_PER_BATCH):
        rows = list(range(first, min(first + LAYOUTS_PER_BATCH, len(seeds))))
        character = _load(name, policy, terrain, seeds[first])
        others = [load_scene(character.config, terrain, seeds[i]).model for i in rows[1:]]
        groups.append((character, rows, [character.scene.model, *others]))
    return groups


def _passive_controller(character: Character) -> HoldController:
    """Every joint held at its home angle."""
    hold = character.scene.home_qpos[character.scene.joint_qpos_adr]
    return HoldController(character.scene.joint_names, hold)


def evaluate_policy(
    source: Path | str,
    terrain: str = "flat",
    trials: int = 5,
    seed: int = 0,
    seconds: float | None = None,
    threads: int = 0,
    passive: bool = False,
    servo_params: Path | str | None = None,
) -> Evaluation:
    """Run ``trials`` episodes of the policy file ``source`` (see the module docstring).

    Args:
        source: a policy.json, or an ONNX policy (``sim2real export``'s or ``wrap-onnx``'s:
            sim/onnx_run.py); with ``passive``, a character name or folder also works.
        servo_params: a servo-parameter file (sim/servo.py): the servos of every trial
            differ from the model as it says (e.g. the rig's values from ``sysid``).
    """
    check_terrain(terrain)
    deviation = None if servo_params is None else load_servo_params(servo_params)
    if str(source).endswith(".onnx"):
        policy: PolicyFile | OnnxPolicy | None = OnnxPolicy(Path(source))
        name: str | Path = policy.character
    elif passive and not str(source).endswith(".json"):
        name, policy = character_dir(source), None
    else:
        if not Path(source).is_file() and not str(source).endswith(".json"):
            raise ConfigError(
                f"{source}: not a policy file; pass a policy.json (e.g. "
                f"models/{source}/policy.json), or add --passive to run {source}'s passive "
                "baseline"
            )
        policy = load_policy(Path(source))
        name = policy.character
    flat = _load(name, policy, "flat", 0, source)
    params = np.zeros(0)
    if isinstance(policy, PolicyFile) and not passive:
        params = policy_params(flat, policy, source)
    seconds = seconds or flat.config.episode_seconds
    noise = np.stack([trial_noise(flat, seed, i) for i in range(trials)])
    starts = start_offsets(flat, trials, seed)
    seeds = [seed + i for i in range(trials)]
    results: dict[str, np.ndarray] = {
        key: np.zeros(trials)
        for key in ("distance", "lateral", "fitness", "fell", "diverged", "effort")
    }
    steps = np.zeros(trials)
    for character, rows, layouts in _trial_groups(flat, name, policy, terrain, seeds):
        if deviation is not None:
            for model in layouts:
                deviate_model(model, deviation)
        controller: Controller | None = _passive_controller(character) if passive else None
        if isinstance(policy, OnnxPolicy) and not passive:
            controller = OnnxController(policy)
        runner = make_runner(character, len(rows), threads, controller=controller)
        if len(layouts) > 1:
            runner.batch.set_models(layouts)  # trial i rides its own layout
        start = starts.take(rows)
        batch = runner.run(np.repeat(params[None], len(rows), axis=0), seconds, noise[rows], start)
        for key in results:
            value = getattr(batch.score, key)
            results[key][rows] = 0.0 if value is None else value
        steps[rows] = batch.steps
    return Evaluation(
        character=flat.name,
        terrain=terrain,
        seconds=seconds,
        seeds=seeds,
        passive=passive,
        servo=None if deviation is None else asdict(deviation),
        distance=results["distance"],
        lateral=results["lateral"],
        fitness=results["fitness"],
        fell=results["fell"].astype(bool),
        diverged=results["diverged"].astype(bool),
        time=steps * flat.config.control_dt,
        effort=results["effort"],
        steady_temperature_c=rig_steady_temperature(flat.name, float(np.mean(results["effort"]))),
    )
