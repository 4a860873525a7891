"""The snowboarder model: structure as in the paper, the loop through the board holds, and
the board's friction is anisotropic, measured by pushing it."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sim2real.characters import character_dir

SCENE = character_dir("snowboarder") / "scene.xml"


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE))


def test_structure_as_in_the_paper(model) -> None:
    actuated = [model.joint(int(model.actuator_trnid[i, 0])).name for i in range(model.nu)]
    assert actuated == ["hip_bend", "hip_twist", "L_knee", "R_knee", "L_ankle", "R_ankle"]
    assert all(model.jnt_type[model.joint(j).id] == mujoco.mjtJoint.mjJNT_HINGE for j in actuated)
    # the hip is one 2-DOF joint between pelvis and torso; both legs end on the board
    assert model.body_jntnum[model.body("torso").id] == 2
    assert model.body("L_shin").parentid == model.body("board").id
    assert model.eq_type[0] == mujoco.mjtEq.mjEQ_WELD
    assert {model.body(int(model.eq_obj1id[0])).name, model.body(int(model.eq_obj2id[0])).name} == {
        "R_foot",
        "board",
    }
    # board-snow contact only through the five explicit pairs along the board
    assert model.npair == 5
    for i in range(model.npair):
        types = {
            int(model.geom_type[model.pair_geom1[i]]),
            int(model.geom_type[model.pair_geom2[i]]),
        }
        assert types == {mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_CAPSULE}
        along, across = model.pair_friction[i, :2]
        assert along < 0.1 < 0.5 < across


def _slide(model, yaw: float, push: np.ndarray, seconds: float = 1.0) -> float:
    """Distance [m] the board slides on level snow, turned by ``yaw``, pushed at ``push``."""
    level = mujoco.MjModel.from_xml_path(str(SCENE))
    level.opt.gravity[:] = [0.0, 0.0, -9.81]
    data = mujoco.MjData(level)
    mujoco.mj_resetDataKeyframe(level, data, 0)
    data.qpos[3:7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
    data.qvel[:] = 0.0
    data.qvel[:3] = push
    start = data.qpos[:2].copy()
    for _ in range(round(seconds / level.opt.timestep)):
        mujoco.mj_step(level, data)
    assert not any(w.number for w in data.warning)
    return float(np.linalg.norm(data.qpos[:2] - start))


@pytest.mark.parametrize("yaw", [0.0, np.pi / 2])
def test_a_board_pushed_along_slides_farther_than_one_pushed_across(model, yaw: float) -> None:
    along = np.array([np.cos(yaw), np.sin(yaw), 0.0]) * 2.0
    across = np.array([-np.sin(yaw), np.cos(yaw), 0.0]) * 2.0
    slid_along, slid_across = _slide(model, yaw, along), _slide(model, yaw, across)
    # mu 0.03 along: it coasts almost 2 m in 1 s; mu 0.8 across: it stops within centimetres
    assert slid_along > 1.8
    assert slid_across < 0.4
    assert slid_along > 5 * slid_across


def test_the_loop_through_the_board_holds_under_random_targets(model) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    rest = data.body("R_foot").xpos - data.body("board").xpos
    rng = np.random.default_rng(0)
    gap = 0.0
    for _ in range(100):
        data.ctrl[:] = rng.uniform(model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1])
        mujoco.mj_step(model, data, nstep=10)
        board = data.xmat[model.body("board").id].reshape(3, 3)
        offset = board.T @ (data.body("R_foot").xpos - data.body("board").xpos)
        gap = max(gap, float(np.linalg.norm(offset - rest)))
    assert gap < 2e-3  # the front binding stays within 2 mm of where it is welded


def test_held_still_it_rides_the_smooth_slope(model) -> None:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(round(5.0 / 0.02)):
        mujoco.mj_step(model, data, nstep=10)
    head_above_board = data.body("head").xpos[2] - data.qpos[2]
    assert data.qpos[0] > 20.0 and head_above_board > 1.5
