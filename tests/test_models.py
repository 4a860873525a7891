"""Every bundled model: menagerie layout, compiles, steps under random targets with no warning."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim2real.characters import available_characters, character_dir
from sim2real.config import load_task
from sim2real.sim.scene import load_scene
from sim2real.sim.terrain import terrain_names

CHARACTERS = available_characters()


def test_spider_is_bundled() -> None:
    assert "spider" in CHARACTERS


@pytest.mark.parametrize("name", CHARACTERS)
def test_model_folder_layout(name: str) -> None:
    folder = character_dir(name)
    for file in (f"{name}.xml", "scene.xml", "task.toml", "README.md"):
        assert (folder / file).is_file(), f"{folder} lacks {file}"


@pytest.mark.parametrize("terrain", terrain_names())
@pytest.mark.parametrize("name", CHARACTERS)
def test_steps_without_warnings_under_random_targets(name: str, terrain: str) -> None:
    task = load_task(character_dir(name))
    scene = load_scene(task, terrain, seed=3)
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, scene.home_key_id)
    rng = np.random.default_rng(0)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    for _ in range(round(2.0 / task.control_dt)):  # 2 s, a new random target every control step
        data.ctrl[:] = rng.uniform(lo, hi)
        mujoco.mj_step(model, data, nstep=task.n_substeps)
    counts = {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning)}
    assert not any(counts.values()), counts
    assert np.all(np.isfinite(data.qpos))


def test_spider_sizes_are_pinned(spider) -> None:
    """A silent model change (a joint added, an actuator lost) fails here loudly."""
    model = spider.scene.model
    assert (model.nq, model.nv, model.nu) == (23, 22, 16)
    assert len(spider.scene.joint_names) == 16
    legs = ["L1", "L2", "L3", "L4", "R1", "R2", "R3", "R4"]
    assert spider.scene.joint_names == tuple(f"{leg}_{j}" for leg in legs for j in ("yaw", "pitch"))
    assert [model.actuator(i).name for i in range(model.nu)] == [
        f"{n}_act" for n in spider.scene.joint_names
    ]


def test_spider_is_one_body_and_eight_rigid_legs(spider) -> None:
    model = spider.scene.model
    torso = model.body("torso").id
    legs = [b for b in range(model.nbody) if model.body_parentid[b] == torso and b != torso]
    assert len(legs) == 8
    for leg in legs:
        # a universal joint: two hinges, one about the vertical axis, one horizontal
        assert model.body_jntnum[leg] == 2
        first = model.body_jntadr[leg]
        axes = model.jnt_axis[first : first + 2]
        assert all(model.jnt_type[first + i] == mujoco.mjtJoint.mjJNT_HINGE for i in range(2))
        assert np.allclose(axes[0], [0, 0, 1])
        assert abs(axes[1][2]) < 1e-9
        # two rigid segments and no further bodies (the segments are not jointed)
        assert model.body_geomnum[leg] == 2
        assert not any(model.body_parentid[b] == leg for b in range(model.nbody))


def test_spider_servo_values_in_one_class(spider) -> None:
    model = spider.scene.model
    assert np.allclose(model.actuator_forcerange, [[-1.4, 1.4]] * 16)
    assert np.allclose(model.actuator_gainprm[:, 0], 5.16)
    assert np.allclose(model.dof_damping[6:], 0.234)
    mass = mujoco.mj_getTotalmass(model)
    assert 1.2 < mass < 1.6
    assert model.body("torso").mass[0] > 16 * 0.0572  # the body carries the servos


def test_spider_home_keyframe_stands(spider) -> None:
    model = spider.scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, spider.scene.home_key_id)
    mujoco.mj_step(model, data, nstep=1000)  # 2 s holding the home targets
    assert 0.06 < data.qpos[2] < 0.09
    assert 1.0 - 2.0 * (data.qpos[4] ** 2 + data.qpos[5] ** 2) > 0.99  # upright
