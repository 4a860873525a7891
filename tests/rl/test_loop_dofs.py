"""``ppo --loop-dofs`` (rl/loop_dofs.py): a fresh network's outputs drive the degrees of
freedom a model's closed loops leave its servos; the policy file stays an ordinary one."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim2real.cli.main import main
from sim2real.errors import ConfigError
from sim2real.policy.policy_file import load_policy
from sim2real.rl.checkpoint import read_checkpoint
from sim2real.rl.loop_dofs import equality_jacobian, output_basis
from sim2real.rl.run import run_ppo
from sim2real.rl.settings import PpoSettings
from sim2real.sim.character import load_character
from sim2real.sim.evaluate import evaluate_policy
from tests.rl.test_ppo_run import SMALL as PPO_SMALL

LEGS = ["L_knee", "R_knee", "L_ankle", "R_ankle"]
SMALL = {**PPO_SMALL, "layouts": 2, "hidden": (3,), "observe_joints": True, "loop_dofs": True}


def _home(character):
    model = character.scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, character.scene.home_key_id)
    mujoco.mj_forward(model, data)
    return model, data


def _residual(character, servo_motion: np.ndarray) -> float:
    """How far the servos' joint velocities ``servo_motion`` [rad/s] break the front
    binding's weld (|J q_dot|), the passive hip moving as best it can to keep it."""
    model, data = _home(character)
    jac = equality_jacobian(model, data)
    qdot = np.zeros(model.nv)
    for name, rate in zip(character.scene.joint_names, servo_motion, strict=True):
        qdot[model.jnt_dofadr[model.joint(name).id]] = rate
    hip = model.jnt_dofadr[model.joint("R_hip").id]
    best, *_ = np.linalg.lstsq(jac[:, [hip]], -jac @ qdot, rcond=None)
    qdot[hip] = best[0]
    return float(np.linalg.norm(jac @ qdot))


def test_the_snowboarders_leg_loop_leaves_its_four_leg_servos_two_degrees_of_freedom() -> None:
    board = load_character("snowboarder")
    names = list(board.scene.joint_names)
    basis = output_basis(board)
    assert basis.shape == (6, 4)  # hip bend, hip twist, and two for the legs' loop
    for column, joint in enumerate(["hip_bend", "hip_twist"]):
        assert basis[:, column] == pytest.approx(np.eye(6)[names.index(joint)])
    legs = [names.index(j) for j in LEGS]
    loop = basis[:, 2:]
    assert np.allclose(loop[[names.index(j) for j in ("hip_bend", "hip_twist")]], 0.0)
    # the legs' half ranges are equal (0.5 rad), so the loop's columns are orthonormal
    assert loop[legs].T @ loop[legs] == pytest.approx(np.eye(2), abs=1e-9)
    for column in loop.T:
        assert _residual(board, column) < 1e-9  # moves the loop without breaking the weld
    assert _residual(board, np.eye(6)[names.index("L_knee")]) > 0.05  # one servo alone does


def test_targets_along_the_loop_move_it_and_targets_across_it_only_squeeze_it() -> None:
    """Held for 0.3 s on the snow, a step of the leg servos' targets along the loop's
    degrees of freedom changes the servos' squeeze (their torque that the weld carries)
    far less than a step of the same size across them, which the weld stops."""
    board = load_character("snowboarder")
    names = list(board.scene.joint_names)
    legs = [names.index(j) for j in LEGS]
    basis = output_basis(board)
    along = basis[legs, 2] / np.linalg.norm(basis[legs, 2])
    across = np.linalg.svd(basis[legs, 2:].T)[2][2]  # orthogonal to both loop columns
    acts = [board.scene.model.actuator(f"{j}_act").id for j in LEGS]

    def squeeze(step: np.ndarray) -> float:
        model, data = _home(board)
        data.ctrl[:] = [data.qpos[model.jnt_qposadr[model.joint(j).id]] for j in names]
        data.ctrl[legs] += step
        for _ in range(150):
            mujoco.mj_step(model, data)
        torque = data.actuator_force[acts]
        loop = basis[legs, 2:]
        return float(np.linalg.norm(torque - loop @ np.linalg.lstsq(loop, torque)[0]))

    rest = squeeze(np.zeros(4))
    assert abs(squeeze(0.1 * along) - rest) < 0.2 * abs(squeeze(0.1 * across) - rest)
    assert abs(squeeze(0.1 * across) - rest) > 50.0  # N m: kp 1500 N m/rad x 0.1 rad, held


def test_a_model_without_a_loop_through_its_servos_is_refused() -> None:
    with pytest.raises(ConfigError, match="no equality constraint of spider's model"):
        output_basis(load_character("spider"))
    # the cyclist's hands hold the handlebar: its two elbows steer it together, one DOF
    assert output_basis(load_character("cyclist")).shape == (2, 1)


def _settings(out: Path, **kw) -> PpoSettings:
    return PpoSettings(init="snowboarder", out=str(out), **{**SMALL, **kw})


def test_a_loop_dofs_run_writes_an_ordinary_policy_whose_targets_stay_on_the_loop(
    tmp_path: Path,
) -> None:
    out = tmp_path / "loop"
    run_ppo(_settings(out), say=lambda line: None)
    policy = load_policy(out / "policy.json")
    assert policy.provenance["settings"]["loop_dofs"] is True
    w = np.asarray(policy.params["layers"][-1]["weight"])
    b = np.asarray(policy.params["layers"][-1]["bias"])
    assert w.shape == (6, 3)  # an output per servo, as every MLP policy file
    basis = output_basis(load_character("snowboarder"))
    onto = basis @ np.linalg.pinv(basis)
    assert np.abs(w).max() > 0.0 and np.allclose(onto @ w, w) and np.allclose(onto @ b, b)
    assert evaluate_policy(out / "policy.json", "flat", 1, 20000).time[0] > 0
    assert read_checkpoint(out)[0].loop_dofs


def test_loop_dofs_is_a_fresh_network_flag(tmp_path: Path, capsys) -> None:
    shipped = Path(__file__).resolve().parents[2] / "models" / "snowboarder" / "policy.json"
    assert main(["ppo", str(shipped), "--out", str(tmp_path / "a"), "--loop-dofs"]) == 2
    assert "--loop-dofs shape a fresh network" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="--loop-dofs trains a fresh network"):
        from sim2real.rl.learner import Learner

        Learner(replace(_settings(tmp_path / "b"), init=str(shipped)), np.random.default_rng(0))
    out = tmp_path / "c"
    run_ppo(_settings(out, loop_dofs=False, iterations=2), say=lambda line: None)
    assert main(["ppo", "--resume", str(out), "--loop-dofs", "--iterations", "4"]) == 2
    assert "drop --loop-dofs" in capsys.readouterr().err
