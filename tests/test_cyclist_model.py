"""The cyclist model: compiles, steps cleanly, the grip loop holds, the elbows steer."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

SCENE = Path(__file__).resolve().parent.parent / "models" / "cyclist" / "scene.xml"


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE))


def _ride(model, law, seconds: float = 10.0, roll_rate: float = 0.2):
    """Ride with elbow targets from ``law(lean, lean_rate)``; returns (time, x, max grip gap)."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.qvel[3] = roll_rate  # a small push sideways
    mujoco.mj_forward(model, data)
    gap = 0.0
    for _ in range(round(seconds / 0.02)):
        lean = float(np.arcsin(data.body("frame").xmat.reshape(3, 3)[2, 1]))
        u = float(np.clip(law(lean, data.qvel[3]), -0.6, 0.6))
        data.ctrl[:] = [u, -u]
        mujoco.mj_step(model, data, nstep=10)
        for hand, site in (("L_hand", "bar_left"), ("R_hand", "bar_right")):
            gap = max(gap, float(np.linalg.norm(data.body(hand).xpos - data.site(site).xpos)))
        if abs(lean) > 0.8:
            break
    assert not any(w.number for w in data.warning), [w.number for w in data.warning]
    return data.time, data.qpos[0], gap


def test_structure_as_in_the_paper(model) -> None:
    assert (model.nq, model.nv, model.nu, model.neq) == (24, 21, 2, 2)
    assert [model.actuator(i).name for i in range(model.nu)] == ["L_elbow_act", "R_elbow_act"]
    for side in ("L", "R"):
        assert model.joint(f"{side}_shoulder").type == mujoco.mjtJoint.mjJNT_BALL
        assert model.joint(f"{side}_elbow").type == mujoco.mjtJoint.mjJNT_HINGE
        assert model.body_jntnum[model.body(f"{side}_hand").id] == 2
    assert model.body("front_wheel").parentid == model.body("fork").id
    assert model.body("fork").parentid == model.body("frame").id


def test_steps_without_warnings_under_random_elbow_targets(model) -> None:
    rng = np.random.default_rng(0)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for _ in range(100):
        data.ctrl[:] = rng.uniform(-0.6, 0.6, 2)
        mujoco.mj_step(model, data, nstep=10)
    assert not any(w.number for w in data.warning)
    assert np.all(np.isfinite(data.qpos))


def test_the_grip_loop_holds_and_a_feedback_law_rides(model) -> None:
    t, x, gap = _ride(model, lambda lean, rate: -1.0 * lean - 0.5 * rate, seconds=15.0)
    assert t == pytest.approx(15.0, abs=0.05) and x > 50.0
    assert gap < 1e-3  # hand to bar under 1 mm


def test_held_elbows_fall(model) -> None:
    t, _, _ = _ride(model, lambda lean, rate: 0.0)
    assert t < 10.0
