"""A character whose model is a URDF (tests/data/quadruped_urdf): loads, stands, anneals."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim2real.cli import main
from sim2real.errors import ConfigError
from sim2real.sim.character import load_character

QUADRUPED = Path(__file__).resolve().parent.parent / "data" / "quadruped_urdf"
JOINTS = tuple(f"{leg}_{j}" for leg in ("fl", "fr", "hl", "hr") for j in ("hip", "knee"))


@pytest.fixture(scope="module")
def quadruped():
    return load_character(QUADRUPED)


def test_urdf_loads_with_free_root_actuators_and_home(quadruped) -> None:
    model = quadruped.scene.model
    assert quadruped.scene.joint_names == JOINTS
    assert (model.nq, model.nv, model.nu) == (15, 14, 8)
    assert model.joint("root").type == mujoco.mjtJoint.mjJNT_FREE
    assert model.body("base").id == quadruped.scene.root_body_id
    assert np.allclose(model.actuator_gainprm[:, 0], 5.16)  # [urdf] kp
    assert np.allclose(model.actuator_biasprm[:, 2], -0.26)  # [urdf] kv
    assert np.allclose(model.actuator_forcerange, [[-1.4, 1.4]] * 8)  # URDF <limit effort>
    assert np.allclose(model.actuator_ctrlrange[::2], [[-0.5, 0.5]] * 4)  # hip limits
    assert np.allclose(model.dof_damping[6:], 0.234)  # URDF <dynamics damping>
    assert np.isclose(mujoco.mj_getTotalmass(model), 0.8 + 4 * (0.06 + 0.04))


def test_home_stands_on_the_floor(quadruped) -> None:
    model = quadruped.scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, quadruped.scene.home_key_id)
    assert np.isclose(data.qpos[2], 0.07 + 0.012, atol=1e-6)  # shin + foot under the hips
    mujoco.mj_step(model, data, nstep=500)
    assert abs(data.qpos[2] - 0.082) < 0.01
    assert 1.0 - 2.0 * (data.qpos[4] ** 2 + data.qpos[5] ** 2) > 0.99


def test_urdf_character_anneals(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["anneal", str(QUADRUPED), "--iterations", "10", "--episode-seconds", "1"]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    policy = json.loads((out / "policy.json").read_text())
    assert policy["model_file"] == "quadruped.urdf" and tuple(policy["joint_names"]) == JOINTS


def _copy(tmp_path: Path) -> Path:
    folder = tmp_path / "quadruped"
    shutil.copytree(QUADRUPED, folder)
    return folder


def test_wrong_root_body_names_the_urdf_root(tmp_path: Path) -> None:
    folder = _copy(tmp_path)
    task = folder / "task.toml"
    task.write_text(task.read_text().replace('root_body = "base"', 'root_body = "torso"'))
    with pytest.raises(ConfigError, match="the URDF's root link is 'base'"):
        load_character(folder)


def test_urdf_table_is_refused_for_an_mjcf_model(spider_copy: Path) -> None:
    task = spider_copy / "task.toml"
    task.write_text(task.read_text() + "\n[urdf]\nkp = 3.0\n")
    with pytest.raises(ConfigError, match=r"\[urdf\] applies only to a .urdf model"):
        load_character(spider_copy)


def test_malformed_urdf_names_the_file(tmp_path: Path) -> None:
    folder = _copy(tmp_path)
    (folder / "quadruped.urdf").write_text("<robot name='q'><link name='base'></robot>")
    with pytest.raises(ConfigError, match=r"quadruped\.urdf: malformed URDF"):
        load_character(folder)
