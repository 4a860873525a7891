"""A character's scene as a compiled MjModel, with names resolved to indices once.

``load_scene(task, terrain, seed)`` reads ``models/<name>/scene.xml`` into an
MjSpec, adds the terrain, compiles, and looks up the actuators, their joints, the
root body and the home keyframe. Hot loops then index arrays, never names.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from sim2real.config import TaskConfig
from sim2real.errors import ConfigError
from sim2real.sim.servo import history_samples
from sim2real.sim.terrain import add_terrain
from sim2real.sim.urdf import ONE_DOF_JOINT_TYPES, attach_urdf
from sim2real.tasks.base import ModelIndex


@dataclass(frozen=True)
class Scene:
    """A compiled scene and the indices the rollout needs.

    Attributes:
        model: the compiled model (terrain included).
        joint_names: actuated joints, in actuator order (canonical keys everywhere).
        joint_range: (n_joints, 2) joint limits [rad].
        joint_qpos_adr: qpos address of each actuated joint.
        root_body_id: the body whose motion scores the episode.
        root_qpos_adr: qpos address of the root's free joint (position then quaternion).
        root_qvel_adr: qvel address of the root's free joint (linear then angular).
        home_key_id: index of the home keyframe.
    """

    model: mujoco.MjModel
    joint_names: tuple[str, ...]
    joint_range: np.ndarray
    joint_qpos_adr: np.ndarray
    root_body_id: int
    root_qpos_adr: int
    root_qvel_adr: int
    home_key_id: int

    @property
    def joint_half_range(self) -> np.ndarray:
        """Each actuated joint's half range (n_joints,) [rad]."""
        return 0.5 * np.diff(self.joint_range, axis=1)[:, 0]

    @property
    def home_qpos(self) -> np.ndarray:
        return self.model.key_qpos[self.home_key_id].copy()

    def task_index(self) -> ModelIndex:
        """Body ids by name, the root's addresses, each named hinge or slide joint's qpos
        and qvel addresses and each named one-value sensor's sensordata address, for the
        task."""
        model = self.model
        bodies = {model.body(i).name: i for i in range(model.nbody) if model.body(i).name}
        joints = {
            model.joint(j).name: (int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j]))
            for j in range(model.njnt)
            if model.joint(j).name and int(model.jnt_type[j]) in ONE_DOF_JOINT_TYPES
        }
        sensors = {
            model.sensor(i).name: int(model.sensor_adr[i])
            for i in range(model.nsensor)
            if model.sensor(i).name and int(model.sensor_dim[i]) == 1
        }
        return ModelIndex(self.root_qpos_adr, self.root_qvel_adr, bodies, joints, sensors)


def file_sha256(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def compile_spec(
    spec: mujoco.MjSpec, source: Path, model_file: Path | None = None
) -> mujoco.MjModel:
    """Compile, turning MuJoCo's errors into a ConfigError that names the file(s)."""
    try:
        return spec.compile()
    except ValueError as exc:
        where = f"{source} (with {model_file.name})" if model_file else f"{source}"
        raise ConfigError(f"{where}: MuJoCo cannot compile the model: {exc}") from exc


def load_spec(scene_file: Path, included: tuple[Path, ...] = ()) -> mujoco.MjSpec:
    """Parse an MJCF file (includes resolved); a syntax error names the file and line.

    Args:
        included: files the scene includes; when the error is inside one of them, it is
            parsed alone so that the message names it and its own line.
    """
    try:
        return mujoco.MjSpec.from_file(str(scene_file))
    except ValueError as exc:
        for inner in included:
            try:
                mujoco.MjSpec.from_file(str(inner))
            except ValueError as inner_exc:
                raise ConfigError(
                    f"{inner}: malformed MJCF (included by {scene_file.name}): {inner_exc}"
                ) from exc
        raise ConfigError(f"{scene_file}: malformed MJCF: {exc}") from exc


def load_scene(task: TaskConfig, terrain: str = "flat", seed: int = 0) -> Scene:
    """Compile ``task``'s scene with ``terrain`` laid out from ``seed``."""
    is_urdf = task.model_file.suffix.lower() == ".urdf"
    spec = load_spec(task.scene_file, () if is_urdf else (task.model_file,))
    if is_urdf:  # URDF has no actuators nor free joint: sim2real.sim.urdf adds them
        attach_urdf(spec, task)
    add_terrain(spec, terrain, seed, task.terrains.get(terrain, {}), task.path)
    keep_actuator_history(spec)
    model = compile_spec(spec, task.scene_file, task.model_file)
    return index_scene(model, task)


def keep_actuator_history(spec: mujoco.MjSpec) -> None:
    """Give every actuator a history buffer, so that its latency can be set per simulation.

    With its delay left at 0 an actuator acts exactly as one without history (checked
    bit for bit); randomization, servo-parameter files and sysid then set
    ``actuator_delay`` on the compiled model (sim/servo.py).
    """
    samples = history_samples(spec.option.timestep)
    for actuator in spec.actuators:
        if actuator.nsample == 0:
            actuator.nsample = samples


def index_scene(model: mujoco.MjModel, task: TaskConfig) -> Scene:
    """Resolve the names ``task`` refers to in ``model``; errors name what is missing."""
    if model.nu == 0:
        raise ConfigError(f"{task.scene_file}: the model has no actuators")
    joint_names = []
    for i in range(model.nu):
        if model.actuator_trntype[i] != mujoco.mjtTrn.mjTRN_JOINT:
            raise ConfigError(
                f"{task.scene_file}: actuator {model.actuator(i).name!r} does not drive a joint"
            )
        joint = model.joint(int(model.actuator_trnid[i, 0]))
        if model.actuator(i).name != f"{joint.name}_act":
            raise ConfigError(
                f"{task.scene_file}: actuator {model.actuator(i).name!r} drives joint "
                f"{joint.name!r}; name it {joint.name + '_act'!r}"
            )
        joint_names.append(joint.name)
    joint_ids = [model.joint(name).id for name in joint_names]
    joint_range = model.jnt_range[joint_ids].copy()
    unlimited = [
        name for name, jid in zip(joint_names, joint_ids, strict=True) if not model.jnt_limited[jid]
    ]
    if unlimited:
        raise ConfigError(f"{task.scene_file}: joints without a range: {', '.join(unlimited)}")

    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, task.root_body)
    if root < 0:
        raise ConfigError(f"{task.path}: [character] root_body {task.root_body!r} is not a body")
    root_joint = model.body_jntadr[root]
    if root_joint < 0 or model.jnt_type[root_joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise ConfigError(f"{task.path}: root_body {task.root_body!r} has no free joint")
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, task.home_keyframe)
    if key < 0:
        raise ConfigError(
            f"{task.scene_file}: no keyframe named {task.home_keyframe!r}; "
            'add <key name="home" .../> to the model'
        )
    return Scene(
        model=model,
        joint_names=tuple(joint_names),
        joint_range=joint_range,
        joint_qpos_adr=model.jnt_qposadr[joint_ids].copy(),
        root_body_id=int(root),
        root_qpos_adr=int(model.jnt_qposadr[root_joint]),
        root_qvel_adr=int(model.jnt_dofadr[root_joint]),
        home_key_id=int(key),
    )
