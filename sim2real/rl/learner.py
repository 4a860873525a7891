"""The learner of a PPO run: the policy's own network as the actor, a critic, their
optimizers, and the policy file they make.

The actor is the MLP policy's network (optionally widened); the critic reads the
policy's inputs and, with ``critic_joints``, every actuated joint's angle and rate
(``critic_names``), which the policy need not read: the critic only trains.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from sim2real.characters import character_dir
from sim2real.controllers.registry import policy_settings
from sim2real.errors import ConfigError
from sim2real.optim.ppo import Adam, Batch, Mlp, PpoConfig, ppo_update
from sim2real.policy.policy_file import load_policy, save_policy
from sim2real.rl.average import Layers, WeightMean
from sim2real.rl.loop_dofs import fold_output, output_basis, project_output
from sim2real.rl.settings import PpoSettings
from sim2real.sim.character import (
    Character,
    load_character,
    load_policy_character,
    make_policy,
    policy_character_dir,
    policy_params,
)
from sim2real.sim.observations import QPOS, QVEL, task_features


def policy_layers(params: dict[str, Any]) -> Layers:
    """(W, b) per layer of an MLP policy file's ``params``."""
    return [
        (np.asarray(layer["weight"], float), np.asarray(layer["bias"], float))
        for layer in params["layers"]
    ]


def widen_layers(layers: Layers, extra: int, rng: np.random.Generator, limit: float) -> Layers:
    """``extra`` hidden units added to a one-hidden-layer network: input weights and
    biases drawn in ±0.3 (within ``limit``), output weights 0, so its outputs are
    unchanged."""
    if extra == 0:
        return layers
    if len(layers) != 2:
        raise ConfigError(
            f"--widen adds units to a network of one hidden layer; this one has {len(layers) - 1}"
        )
    (w1, b1), (w2, b2) = layers
    scale = min(0.3, limit)
    w1 = np.vstack([w1, rng.uniform(-scale, scale, (extra, w1.shape[1]))])
    b1 = np.concatenate([b1, rng.uniform(-scale, scale, extra)])
    w2 = np.hstack([w2, np.zeros((w2.shape[0], extra))])
    return [(w1, b1), (w2, b2)]


def critic_names(character: Character, joints: bool) -> tuple[str, ...]:
    """What the critic reads besides the policy's inputs: with ``joints``, ``qpos:`` and
    ``qvel:`` of every actuated joint; else nothing."""
    if not joints:
        return ()
    return tuple(n for j in character.scene.joint_names for n in (QPOS + j, QVEL + j))


#: the scale of a joint's rate among a network's or the critic's inputs [rad/s]
RATE_SCALE = 5.0


def critic_scale(character: Character, joints: bool) -> np.ndarray:
    """The scales of ``critic_names``: each joint's half range [rad], then 5 rad/s."""
    if not joints:
        return np.zeros(0)
    half = character.scene.joint_half_range
    return np.ravel(np.column_stack([half, np.full(len(half), RATE_SCALE)]))


def is_policy_file(init: str) -> bool:
    """Whether a run's ``init`` names a policy file (else a character: a fresh network)."""
    return init.endswith(".json")


class Start(NamedTuple):
    """What a run's network starts from: the character's model folder, the controller
    settings its task.toml is overridden with, the control period [s] (None: the
    task's), the layers and the bound on every weight."""

    folder: Path
    overrides: dict[str, Any]
    control_dt: float | None
    layers: Layers
    weight_limit: float


def _from_policy(source: Path) -> Start:
    """The start of the MLP policy file ``source``: its own settings and weights."""
    policy = load_policy(source)
    if policy.controller_type != "mlp":
        raise ConfigError(
            f"{source}: a {policy.controller_type!r} policy; `sim2real ppo` trains MLP "
            "policies (the snowboarder's and the cyclist's); anneal the others"
        )
    base = load_policy_character(policy, "flat", 0, source=source)  # no bumps to compile
    policy_params(base, policy, source)  # refuses a policy for another model version
    return Start(
        policy_character_dir(policy, source),
        policy_settings(policy.controller_type, policy.hyperparameters),
        policy.control_dt,
        policy_layers(policy.params),
        float(policy.hyperparameters["weight_limit"]),
    )


def fresh_inputs(
    character: Character, joints: bool, extra: tuple[tuple[str, float], ...] = ()
) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """A fresh network's inputs and their scales: the task's, then, with ``joints``, each
    actuated joint's angle (scaled by its half range [rad]) and rate (5 rad/s) that the
    task's do not already hold, then each (name, scale) of ``extra`` (``check_observe``
    refuses one already there)."""
    controller = character.controller
    names = list(controller.observation_names)
    scale = [float(v) for v in controller.observation_scale]
    if joints:
        half = character.scene.joint_half_range
        for joint, half_range in zip(character.scene.joint_names, half, strict=True):
            for name, value in ((joint, float(half_range)), (f"{joint}_rate", RATE_SCALE)):
                if name not in names:
                    names.append(name)
                    scale.append(value)
    for name, value in extra:
        names.append(name)
        scale.append(float(value))
    return tuple(names), tuple(scale)


def check_observe(character: Character, s: PpoSettings) -> None:
    """Refuse an ``s.observe`` input the task does not offer, one given twice or already
    among the network's inputs (the task's, or ``--observe-joints'``), or a scale that is
    not a positive number.

    Raises:
        ConfigError: naming the input and what to do.
    """
    offered = task_features(character)
    held, _ = fresh_inputs(character, s.observe_joints)
    seen: set[str] = set()
    for name, scale in s.observe:
        if name not in offered:
            raise ConfigError(
                f"--observe {name}: not a feature of the {s.init} task; it offers "
                f"{', '.join(offered) or 'none by name'}"
            )
        if name in held or name in seen:
            raise ConfigError(
                f"--observe {name}: the network reads it already (the task's inputs, "
                "--observe-joints' or an earlier --observe); drop it"
            )
        if not (math.isfinite(scale) and scale > 0.0):
            raise ConfigError(
                f"--observe {name}:{scale:g}: the scale must be a positive number in the "
                "feature's units"
            )
        seen.add(name)


def _fresh_network(s: PpoSettings, rng: np.random.Generator) -> Start:
    """A new MLP for the character ``s.init``: the task's network, or with ``s.hidden``,
    ``s.observe_joints`` and ``s.observe`` other layers and more inputs, its weights drawn
    by ``rng`` as the task's ``init_scale`` says, at ``s.control_dt`` (None: the task's).

    Raises:
        ConfigError: the task's network is not an MLP, or ``check_observe`` refuses an
            input.
    """
    folder = character_dir(s.init)
    base = load_character(folder, "flat", 0, control_dt=s.control_dt)
    if base.controller.type_name != "mlp":
        raise ConfigError(
            f"{s.init}: its task.toml has a {base.controller.type_name!r} controller; "
            "`sim2real ppo` trains MLP networks (the snowboarder's and the cyclist's)"
        )
    check_observe(base, s)
    names, scale = fresh_inputs(base, s.observe_joints, s.observe)
    overrides: dict[str, Any] = {
        "observations": names,
        "observation_scale": scale,
        "hidden": s.hidden or base.controller.hidden,
    }
    net = load_character(folder, "flat", 0, controller_overrides=overrides, control_dt=s.control_dt)
    controller = net.controller
    params = controller.initial_params(rng)
    layers = [(w[0].copy(), b[0].copy()) for w, b in controller.layers(params)]
    return Start(folder, overrides, s.control_dt, layers, controller.weight_limit)


class Learner:
    """Actor, critic and optimizers, from ``settings.init`` (a policy file, or a character
    for a fresh network); ``rng`` draws a fresh network's weights, the widened units and
    the critic's first weights (and later the minibatches).

    Raises:
        ConfigError: the policy or the task is not an MLP one, an unknown character,
            --widen on a deeper network, or an --observe input the task does not offer.
        PolicyMismatchError: a policy for another version of the character's model.
    """

    def __init__(self, settings: PpoSettings, rng: np.random.Generator) -> None:
        self.settings = s = settings
        self.rng = rng
        fresh = not is_policy_file(s.init)
        if s.loop_dofs and not fresh:
            raise ConfigError(
                f"--loop-dofs: {s.init} has an output per servo; --loop-dofs trains a fresh "
                "network (name the character)"
            )
        start = _fresh_network(s, rng) if fresh else _from_policy(Path(s.init))
        limit = start.weight_limit
        layers = widen_layers(start.layers, s.widen, rng, limit)
        overrides = {**start.overrides, "hidden": tuple(len(b) for _, b in layers[:-1])}
        self.character = load_character(
            start.folder, s.terrain, 0, controller_overrides=overrides, control_dt=start.control_dt
        )
        #: M (servos x outputs) of ``--loop-dofs``: the servos' pre-tanh outputs are M
        #: times the actor's (None: an output per servo)
        self.output_basis = output_basis(self.character) if s.loop_dofs else None
        if self.output_basis is not None:
            layers = project_output(layers, self.output_basis)
        controller = self.character.controller
        self.observation_names = tuple(controller.observation_names)
        self.scale = np.asarray(controller.observation_scale, float)
        self.actor = Mlp(layers)
        self.log_std = np.full(layers[-1][1].shape[0], np.log(s.std))
        extra = critic_names(self.character, s.critic_joints)
        n_critic = len(self.observation_names) + len(extra)
        self.critic = Mlp.random([n_critic, *s.critic_hidden, 1], rng, out_scale=0.1)
        self.opt_actor = Adam([*self.actor.params(), self.log_std], s.lr_actor)
        self.opt_critic = Adam(self.critic.params(), s.lr_critic)
        self.mean = WeightMean()  # the checkpoints' networks from ``average_from`` on
        self.cfg = PpoConfig(
            epochs=s.epochs,
            minibatch=s.minibatch,
            lr_actor=s.lr_actor,
            lr_critic=s.lr_critic,
            weight_limit=limit,
        )

    def servo_outputs(self, u: np.ndarray) -> np.ndarray:
        """The servos' pre-tanh outputs (B, servos) of the actor's (B, outputs) ``u``."""
        return u if self.output_basis is None else u @ self.output_basis.T

    def features(self, obs: np.ndarray) -> np.ndarray:
        """The network's inputs: observations over their scales (as the MLP divides them)."""
        return obs / self.scale

    def params(self, layers: Layers | None = None) -> np.ndarray:
        """The MLP controller's parameter vector of ``layers`` (None: the actor's mean),
        the output basis of ``--loop-dofs`` folded into the last layer."""
        layers = fold_output(self.actor.layers if layers is None else layers, self.output_basis)
        as_json = [{"weight": w.tolist(), "bias": b.tolist()} for w, b in layers]
        return self.character.controller.params_from_json({"layers": as_json})

    def write_policy(self, path: Path, iteration: int, averaged: bool = False) -> Path:
        """The actor's mean (``averaged``: the mean of the checkpoints' networks, its
        provenance naming their iterations) as a policy file at ``path``, its provenance
        the command."""
        s = self.settings
        provenance: dict[str, Any] = {
            "command": s.command,
            "trainer": "ppo",
            "init": s.init,
            "iterations": iteration,
            "settings": {k: v for k, v in vars(s).items() if k not in ("command", "out")},
        }
        layers = None
        if averaged:
            layers = self.mean.mean()
            provenance["mean_of_iterations"] = list(self.mean.iterations)
        save_policy(make_policy(self.character, self.params(layers), provenance), path)
        return path

    def update(self, batch: Batch, iteration: int) -> dict[str, float]:
        """PPO's update on one iteration's ``batch`` (the critic alone in the warm-up)."""
        train_actor = iteration >= self.settings.warmup
        return ppo_update(
            self.actor,
            self.log_std,
            self.critic,
            self.opt_actor,
            self.opt_critic,
            batch,
            self.cfg,
            self.rng,
            train_actor,
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array of the learner's state, by name (the checkpoint's NPZ)."""
        out: dict[str, np.ndarray] = {"log_std": self.log_std}
        for name, net in (("actor", self.actor), ("critic", self.critic)):
            for i, a in enumerate(net.params()):
                out[f"{name}{i}"] = a
        for name, opt in (("opt_actor", self.opt_actor), ("opt_critic", self.opt_critic)):
            for key, a in opt.state().items():
                out[f"{name}_{key}"] = a
        return {**out, **self.mean.arrays()}

    def load_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Restore what ``arrays`` returned."""
        self.log_std[...] = arrays["log_std"]
        for name, net in (("actor", self.actor), ("critic", self.critic)):
            for i, a in enumerate(net.params()):
                a[...] = arrays[f"{name}{i}"]
        for name, opt in (("opt_actor", self.opt_actor), ("opt_critic", self.opt_critic)):
            prefix = f"{name}_"
            opt.load({k[len(prefix) :]: v for k, v in arrays.items() if k.startswith(prefix)})
        self.mean.load_arrays(arrays)
