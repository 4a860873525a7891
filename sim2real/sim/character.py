"""A character, assembled: its task.toml, compiled scene, controller and task.

Also the link between characters and policy files: building a PolicyFile from
annealed parameters, and checking that a loaded policy belongs to this model.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from sim2real import __version__
from sim2real.characters import character_dir, models_root
from sim2real.config import (
    HISTORY_S,
    TaskConfig,
    latency_fits_history,
    load_task,
    steps_physics_evenly,
)
from sim2real.controllers.base import Controller
from sim2real.controllers.registry import (
    controller_config,
    make_controller,
    policy_settable,
    policy_settings,
)
from sim2real.errors import ConfigError, PolicyMismatchError
from sim2real.policy.policy_file import PolicyFile
from sim2real.sim.numerics import numerics
from sim2real.sim.rollout import EpisodeRunner
from sim2real.sim.scene import Scene, file_sha256, load_scene
from sim2real.sim.servo import ServoDeviation, deviate_model
from sim2real.tasks import Task, make_task


@dataclass(frozen=True)
class Character:
    """Everything needed to simulate and score one character on one terrain."""

    config: TaskConfig
    scene: Scene
    controller: Controller
    task: Task
    terrain: str
    terrain_seed: int

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def model_sha256(self) -> str:
        return file_sha256(self.config.model_file)


def with_randomize_copies(config: TaskConfig, copies: int) -> TaskConfig:
    """``config`` with its ``[randomize] copies`` replaced by ``copies`` (``anneal --copies``).

    Raises:
        ConfigError: the task has no ``[randomize]`` section to take copies from.
    """
    if config.randomize is None:
        raise ConfigError(
            f"--copies {copies}: {config.path} has no [randomize] section to take copies "
            "from; add one (see models/spider/task.toml) or drop --copies"
        )
    return replace(config, randomize=replace(config.randomize, copies=copies))


def with_control_dt(config: TaskConfig, control_dt: float, where: str = "control_dt") -> TaskConfig:
    """``config`` with its ``[control] control_dt`` [s] replaced: ``anneal --control-dt``
    (``where``: what to name in errors), or the period a policy was made at.

    Raises:
        ConfigError: the task's ``sim_dt`` does not divide ``control_dt``, or its
            ``[randomize] latency_steps`` would outlast the actuator history kept.
    """
    if not steps_physics_evenly(control_dt, config.sim_dt):
        raise ConfigError(
            f"{where} {control_dt} s: {config.path} steps the physics every sim_dt = "
            f"{config.sim_dt} s, which must divide the control period; try a multiple of it"
        )
    latency = config.randomize.latency_steps[1] if config.randomize is not None else 0
    if not latency_fits_history(latency, control_dt):
        raise ConfigError(
            f"{where} {control_dt} s: {config.path}'s [randomize] latency_steps (up to "
            f"{latency}) would last longer than the {HISTORY_S} s of actuator history kept"
        )
    return replace(config, control_dt=control_dt)


def load_character(
    name_or_path: str | Path,
    terrain: str = "flat",
    seed: int = 0,
    servo: ServoDeviation | None = None,
    effort_penalty: float | None = None,
    effort_free: float | None = None,
    controller_overrides: Mapping[str, Any] | None = None,
    randomize_copies: int | None = None,
    control_dt: float | None = None,
) -> Character:
    """Load a bundled character by name, or a model folder by path.

    Args:
        servo: make its servos differ from the servo model this way (``anneal
            --servo-params``: train on a rig's fitted servos); None: the model's own.
        effort_penalty, effort_free: replace the task.toml's ``[fitness]`` values
            (``anneal --effort-penalty/--effort-free``); None: keep it.
        controller_overrides: replace fields of the task's ``[controller]`` section
            (``anneal --anneal-frequency``: ``{"anneal_frequency": True}``; a policy's own
            settings, ``load_policy_character``).
        randomize_copies: replace the task's ``[randomize] copies`` (``anneal --copies``:
            with ``terrain_seeds``, the copies ride layouts 0 to N-1); None: keep it.
        control_dt: replace the task's control period [s] (``anneal --control-dt``; a
            policy's own, ``load_policy_character``); None: keep it.
    """
    config = load_task(character_dir(name_or_path), check_controller=controller_config)
    if randomize_copies is not None:
        config = with_randomize_copies(config, randomize_copies)
    if control_dt is not None:
        config = with_control_dt(config, control_dt)
    if effort_penalty is not None:
        config = replace(config, fitness=replace(config.fitness, effort_penalty=effort_penalty))
    if effort_free is not None:
        config = replace(config, fitness=replace(config.fitness, effort_free=effort_free))
    controller_settings = controller_config(config.controller)
    if controller_overrides:
        known = {f.name for f in fields(controller_settings)}  # type: ignore[arg-type]
        unknown = sorted(set(controller_overrides) - known)
        if unknown:
            raise ConfigError(
                f"{config.path}: a {controller_settings.type!r} controller has no setting "
                f"{', '.join(unknown)}; its settings: {', '.join(sorted(known - {'type'}))}"
            )
        controller_settings = replace(controller_settings, **controller_overrides)  # type: ignore[type-var]
    scene = load_scene(config, terrain, seed)
    if servo is not None:
        deviate_model(scene.model, servo)
    controller = make_controller(controller_settings, scene.joint_names, scene.joint_range)
    task = make_task(
        config.fitness, controller.observation_names, scene.task_index(), str(config.path)
    )
    return Character(config, scene, controller, task, terrain, seed)


def make_runner(
    character: Character,
    n_sims: int,
    n_threads: int = 0,
    closed_loop: bool = False,
    controller: Controller | None = None,
) -> EpisodeRunner:
    """An EpisodeRunner for up to ``n_sims`` episodes of ``character`` at its control rate.

    Args:
        controller: drive the character with this one instead of its task's (e.g. the
            passive baseline of ``evaluate --passive``).
    """
    cfg = character.config
    return EpisodeRunner(
        character.scene,
        controller or character.controller,
        character.task,
        cfg.control_dt,
        cfg.n_substeps,
        n_sims=n_sims,
        n_threads=n_threads,
        closed_loop=closed_loop,
    )


def make_policy(character: Character, params: np.ndarray, provenance: dict[str, Any]) -> PolicyFile:
    """The policy file for ``params`` of ``character``'s controller; its provenance
    records the package version and the numerics it was made with (sim/numerics.py)."""
    provenance = {**provenance, "package_version": __version__, "numerics": numerics()}
    folder = character.config.path.parent.resolve()
    if folder.parent != models_root().resolve():  # not bundled: where to find it again
        provenance["model_dir"] = str(folder)
    return PolicyFile(
        character=character.name,
        model_file=character.config.model_file.name,
        model_sha256=character.model_sha256,
        controller_type=character.controller.type_name,
        hyperparameters=character.controller.hyperparameters(),
        joint_names=character.scene.joint_names,
        control_dt=character.config.control_dt,
        params=character.controller.params_to_json(params),
        provenance=provenance,
    )


def check_policy_model(
    character: Character,
    where: str,
    model_sha256: str,
    joint_names: tuple[str, ...],
    control_dt: float,
) -> None:
    """Refuse a policy (a policy file, an ONNX file's metadata) made for another version
    of ``character``'s model, other joints or another control period [s]; ``where``
    prefixes the message (the file).

    Raises:
        PolicyMismatchError: naming what differs.
    """
    if model_sha256 != character.model_sha256:
        raise PolicyMismatchError(
            f"{where} the policy was made for another version of "
            f"{character.config.model_file} (model_sha256 {model_sha256[:12]}..., "
            f"this model is {character.model_sha256[:12]}...). Anneal a new policy for this "
            "model, or check out the model the policy was made for."
        )
    if joint_names != character.scene.joint_names:
        raise PolicyMismatchError(
            f"{where} its joints {', '.join(joint_names)} differ from "
            f"{character.name}'s: {', '.join(character.scene.joint_names)}"
        )
    if abs(control_dt - character.config.control_dt) > 1e-12:
        raise PolicyMismatchError(
            f"{where} control_dt {control_dt} s; the task uses {character.config.control_dt} s"
        )


def load_policy_character(
    policy: PolicyFile,
    terrain: str = "flat",
    seed: int = 0,
    servo: ServoDeviation | None = None,
    *,
    source: Path | str | None = None,
) -> Character:
    """The character ``policy`` runs on: its task.toml, with the controller settings a
    policy may hold for itself (``ControllerType.policy_settable``: an FDC policy whose
    frequency was annealed) and its control period (a policy runs at the rate it was
    made for, ``anneal --control-dt``) taken from the policy. ``source``: the policy's
    file, named in errors."""
    overrides = policy_settings(policy.controller_type, policy.hyperparameters)
    folder = policy_character_dir(policy, source)
    return load_character(
        folder, terrain, seed, servo, controller_overrides=overrides, control_dt=policy.control_dt
    )


def policy_character_dir(policy: PolicyFile, source: Path | str | None = None) -> Path:
    """The model folder of ``policy``'s character: a bundled one or ``./<character>``
    (``character_dir``), else the folder its provenance recorded when it was annealed
    on a model folder outside the bundled ones (``model_dir``, an absolute path).

    Raises:
        ConfigError: neither is there; the message says where it was annealed from and
            what to do.
    """
    name = policy.character
    try:
        return character_dir(name)
    except ConfigError:
        pass  # neither bundled nor ./<name>: the folder it was annealed on, if still there
    recorded = policy.provenance.get("model_dir")
    if isinstance(recorded, str) and (Path(recorded) / "task.toml").is_file():
        return Path(recorded)
    where = f"{source}: " if source is not None else ""
    was = f" (it was annealed on {recorded}, which is gone)" if isinstance(recorded, str) else ""
    raise ConfigError(
        f"{where}the policy is for character {name!r}, which is neither bundled nor a model "
        f"folder ./{name}{was}; run the command from the folder that holds {name}/, or "
        f"copy the model folder there"
    )


def policy_params(
    character: Character,
    policy: PolicyFile,
    source: Path | str,
    settable_may_differ: bool = False,
) -> np.ndarray:
    """The parameter vector of ``policy``, after checking it fits ``character``.

    ``settable_may_differ``: the controller settings a policy may hold for itself
    (``ControllerType.policy_settable``) may differ from the character's, as long as its
    parameters fit the character's controller (``anneal --init`` of a fixed-frequency
    FDC policy into a run that anneals the frequency); so may its control period (``anneal
    --init`` of a policy made at another rate: its parameters are only a start).

    Raises:
        PolicyMismatchError: another character or model version, other joints, another
            controller type or other hyper-parameters.
    """
    where = f"{source}:"
    if policy.character != character.name:
        raise PolicyMismatchError(
            f"{where} the policy is for character {policy.character!r}, not {character.name!r}"
        )
    control_dt = character.config.control_dt if settable_may_differ else policy.control_dt
    check_policy_model(character, where, policy.model_sha256, tuple(policy.joint_names), control_dt)
    if policy.controller_type != character.controller.type_name:
        raise PolicyMismatchError(
            f"{where} controller type {policy.controller_type!r}; the task uses "
            f"{character.controller.type_name!r}"
        )
    expected = character.controller.hyperparameters()
    held = dict(policy.hyperparameters)
    if settable_may_differ:  # the parameters say what they need (params_from_json checks)
        for key in policy_settable(policy.controller_type):
            held.pop(key, None)
            if key in expected:
                held[key] = expected[key]
    if held != expected:
        keys = sorted(k for k in held.keys() | expected.keys() if held.get(k) != expected.get(k))
        ours = {k: policy.hyperparameters.get(k) for k in keys}
        theirs = {k: expected.get(k) for k in keys}
        raise PolicyMismatchError(
            f"{where} controller hyper-parameters {ours} differ from the task's {theirs}"
        )
    try:
        return character.controller.params_from_json(policy.params)
    except PolicyMismatchError as exc:
        raise PolicyMismatchError(f"{where} {exc}") from exc
