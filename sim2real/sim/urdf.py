"""A URDF robot as a character: MuJoCo compiles the URDF; this adds what URDF lacks.

A task.toml may name a URDF as its model (``[character] model = "robot.urdf"``); its
``scene.xml`` then holds only the world (floor, light, options) and includes nothing.
``attach_urdf`` parses the URDF with MuJoCo's own URDF compiler and adds:

- a free joint ``root`` on the URDF's root link (URDF robots are fixed to the world);
- a position actuator ``<joint>_act`` on every limited revolute or prismatic joint, with
  the joint's limits as ``ctrlrange``, ``kp``/``kv`` and ``armature`` from the task's
  ``[urdf]`` table, and the URDF's ``<limit effort>`` as the force limit (``[urdf]
  force`` where the effort is 0). Continuous and unlimited joints stay passive; URDF
  ``<dynamics damping friction>`` become joint damping and friction loss;
- a ``home`` keyframe: every joint at 0 (or the nearest limit), the root raised so that
  the robot's lowest geom touches z = 0.

Then the robot is attached to the scene's world at the origin, names unchanged.
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim2real.config import TaskConfig, UrdfConfig
from sim2real.errors import ConfigError

_PREFIX = "urdf:"  # MuJoCo warns about attaching without a prefix; it is removed after
#: joint types with one degree of freedom (one qpos, one qvel): the ones given servos here,
#: and the ones a task reads as an angle and a rate (sim/scene.py ``task_index``)
ONE_DOF_JOINT_TYPES = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))


def _compile(spec: mujoco.MjSpec, task: TaskConfig) -> mujoco.MjModel:
    try:
        return spec.compile()
    except ValueError as exc:
        raise ConfigError(f"{task.model_file}: MuJoCo cannot compile the URDF: {exc}") from exc


def _lowest_z(model: mujoco.MjModel, qpos: np.ndarray) -> float:
    """World z [m] of the lowest point of any geom's bounding box at ``qpos``."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    lows = []
    for g in range(model.ngeom):
        center = data.geom_xmat[g].reshape(3, 3) @ model.geom_aabb[g, :3] + data.geom_xpos[g]
        extent = np.abs(data.geom_xmat[g].reshape(3, 3)[2]) @ model.geom_aabb[g, 3:]
        lows.append(center[2] - extent)
    if not lows:
        raise ConfigError("the URDF has no collision geometry to stand on")
    return float(min(lows))


def robot_spec(task: TaskConfig) -> mujoco.MjSpec:
    """The URDF of ``task`` as an MjSpec with a free root, actuators and a home key."""
    gains = task.urdf or UrdfConfig()
    try:
        spec = mujoco.MjSpec.from_file(str(task.model_file))
    except ValueError as exc:
        raise ConfigError(f"{task.model_file}: malformed URDF: {exc}") from exc
    roots = list(spec.worldbody.bodies)  # the links that are no joint's child
    if len(roots) != 1:
        raise ConfigError(
            f"{task.model_file}: the URDF has {len(roots)} root links "
            f"({', '.join(b.name for b in roots)}); it needs exactly one"
        )
    root = roots[0]
    if root.first_joint() is not None:
        raise ConfigError(f"{task.model_file}: root link {root.name!r} already has a joint")
    if root.name != task.root_body:
        raise ConfigError(
            f"{task.path}: [character] root_body {task.root_body!r}: the URDF's root link "
            f"is {root.name!r}; set root_body = {root.name!r}"
        )
    root.add_freejoint(name="root")
    fixed = _compile(spec, task)
    for j in range(fixed.njnt):
        if int(fixed.jnt_type[j]) not in ONE_DOF_JOINT_TYPES or not fixed.jnt_limited[j]:
            continue
        name = fixed.joint(j).name
        spec.joint(name).armature = gains.armature
        effort = fixed.jnt_actfrcrange[j, 1] if fixed.jnt_actfrclimited[j] else 0.0
        force = effort if effort > 0 else gains.force
        actuator = spec.add_actuator(
            name=f"{name}_act", target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT
        )
        actuator.set_to_position(kp=gains.kp, kv=gains.kv)
        actuator.ctrlrange = fixed.jnt_range[j]
        actuator.forcerange = [-force, force]
        actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        actuator.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    model = _compile(spec, task)
    qpos = model.qpos0.copy()
    for j in range(1, model.njnt):
        if model.jnt_limited[j]:
            adr = model.jnt_qposadr[j]
            qpos[adr] = np.clip(0.0, *model.jnt_range[j])
    qpos[2] -= _lowest_z(model, qpos)
    ctrl = [qpos[model.jnt_qposadr[model.actuator_trnid[a, 0]]] for a in range(model.nu)]
    spec.add_key(name=task.home_keyframe, qpos=qpos, ctrl=ctrl)
    return spec


def attach_urdf(scene: mujoco.MjSpec, task: TaskConfig) -> None:
    """Add ``task``'s URDF robot (see the module docstring) to the ``scene`` spec."""
    robot = robot_spec(task)
    frame = scene.worldbody.add_frame()
    scene.attach(robot, frame=frame, prefix=_PREFIX)
    for elements in (scene.bodies, scene.joints, scene.geoms, scene.sites, scene.actuators):
        for element in elements:
            element.name = element.name.removeprefix(_PREFIX)
    for key in scene.keys:
        key.name = key.name.removeprefix(_PREFIX)
    for actuator in scene.actuators:
        actuator.target = actuator.target.removeprefix(_PREFIX)
