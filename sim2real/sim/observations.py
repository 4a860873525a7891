"""Named observation vectors: a task's features, joint positions and joint velocities.

What ``sim2real.envs`` observes and what an ONNX policy trained on it reads. A name is
one of

- a feature of the character's task (``lean``, ``speed``, ... : tasks/ride.py),
- ``qpos:<joint>``: an actuated joint's angle [rad],
- ``qvel:<joint>``: its angular velocity [rad/s].

The joint entries are what the deploy loop builds from a servo bus (deploy/loop.py), so
a policy that reads only those runs on the rig; task features run in simulation
(``evaluate``, the environments).

``ObservingTask`` wraps a character's task so that ``EpisodeRunner`` hands a controller
those names: fitness and falls stay the task's own.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sim2real.errors import ConfigError
from sim2real.tasks import make_task
from sim2real.tasks.base import EpisodeScore, RootTrajectory, SimState

if TYPE_CHECKING:
    from sim2real.sim.character import Character

QPOS, QVEL = "qpos:", "qvel:"


def default_observation_names(character: Character) -> tuple[str, ...]:
    """The task's named observations (``[controller] observations``), then every actuated
    joint's position, then every joint's velocity."""
    joints = character.scene.joint_names
    return (
        *character.task.observation_names,
        *(QPOS + j for j in joints),
        *(QVEL + j for j in joints),
    )


def task_features(character: Character) -> tuple[str, ...]:
    """The names of the features ``character``'s task offers (the riders' named features;
    () for a task that names none)."""
    offered = getattr(character.task, "features", None)
    return tuple(offered()) if callable(offered) else ()


class NamedObservations:
    """Builds (B, len(names)) observations from a ``SimState``.

    Raises:
        ConfigError: a name that is no task feature nor ``qpos:``/``qvel:`` of an actuated
            joint; the message lists the valid names.
    """

    def __init__(self, character: Character, names: tuple[str, ...] | None = None) -> None:
        self.names = default_observation_names(character) if names is None else tuple(names)
        scene, model = character.scene, character.scene.model
        joints = list(scene.joint_names)
        dof_adr = model.jnt_dofadr[model.actuator_trnid[:, 0]]
        features = [n for n in self.names if not n.startswith((QPOS, QVEL))]
        valid = task_features(character)

        def known(name: str) -> bool:
            if name.startswith((QPOS, QVEL)):
                return name.split(":", 1)[1] in joints
            return name in valid

        bad = [n for n in self.names if not known(n)]
        if bad:
            what = f"task features {', '.join(valid)}; " if valid else "no task features; "
            raise ConfigError(
                f"unknown observation(s) {', '.join(bad)} for {character.name}: it offers "
                f"{what}qpos:<joint> and qvel:<joint> of its joints {', '.join(joints)}"
            )
        # the task's features, built by a task of the same [fitness] observing just them
        self._features = make_task(
            character.config.fitness,
            tuple(dict.fromkeys(features)),
            scene.task_index(),
            f"{character.config.path} (observations {', '.join(features)})",
        )
        column = {name: i for i, name in enumerate(dict.fromkeys(features))}
        #: per name: ("f", feature column) | ("q", qpos address) | ("v", qvel address)
        self._plan: list[tuple[str, int]] = []
        for name in self.names:
            if name.startswith(QPOS):
                self._plan.append(("q", int(scene.joint_qpos_adr[joints.index(name[5:])])))
            elif name.startswith(QVEL):
                self._plan.append(("v", int(dof_adr[joints.index(name[5:])])))
            else:
                self._plan.append(("f", column[name]))
        self._has_features = bool(features)

    def __len__(self) -> int:
        return len(self.names)

    def observe(self, state: SimState) -> np.ndarray:
        """(B, len(names)) float64 observations."""
        feats = self._features.observe(state) if self._has_features else None
        out = np.empty((state.qpos.shape[0], len(self._plan)))
        for i, (kind, k) in enumerate(self._plan):
            if kind == "q":
                out[:, i] = state.qpos[:, k]
            elif kind == "v":
                out[:, i] = state.qvel[:, k]
            else:
                out[:, i] = feats[:, k]  # type: ignore[index]
        return out


class ObservingTask:
    """A character's task that observes ``names`` (NamedObservations) instead of its own
    features; fallen and score are the task's."""

    def __init__(self, character: Character, names: tuple[str, ...]) -> None:
        self.base = character.task
        self.observations = NamedObservations(character, names)
        self.observation_names = self.observations.names
        self.ends_early = self.base.ends_early

    def observe(self, state: SimState) -> np.ndarray:
        return self.observations.observe(state)

    def fallen(self, state: SimState) -> np.ndarray:
        return self.base.fallen(state)

    def score(
        self,
        trajectory: RootTrajectory,
        diverged: np.ndarray,
        fallen: np.ndarray,
        effort: np.ndarray | None = None,
    ) -> EpisodeScore:
        return self.base.score(trajectory, diverged, fallen, effort)
