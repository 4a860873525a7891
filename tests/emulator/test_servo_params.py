"""The virtual chain plays a rig whose servos differ from the model (a servo-parameter file)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim2real.cli import main
from sim2real.emulator.server import Emulator
from sim2real.hal.dynamixel import DynamixelBus
from sim2real.servos.clock import ManualClock
from sim2real.sim.servo import rig_actuator
from tests.sim.conftest import HIDDEN


def test_the_physics_takes_the_servo_model_and_its_deviation(rig) -> None:
    with Emulator(rig, physics=True, servo=HIDDEN, clock=ManualClock()) as emu:
        bus = DynamixelBus(rig=rig, port_name=emu.path)
        bus.open()
        bus.configure()
        physics = emu.physics
        model = physics.model
        nominal = rig_actuator(rig)
        _, act, _, dof, _ = physics.joints[0]
        emu.step(0.01)
        assert model.actuator_gainprm[act, 0] == 0.0  # torque off: a limp joint
        bus.set_torque(True)
        bus.write_targets({name: 0.0 for name in rig.joint_names})
        # the emulator answers first and steps the physics after: once a read has been
        # answered, the writes before it are in, and the next physics step takes them
        bus.read_state()
        emu.step(0.01)
        assert model.actuator_delay[act] == pytest.approx(0.02)
        assert model.dof_frictionloss[dof] == pytest.approx(2 * nominal.frictionloss)
        assert model.dof_damping[dof] == pytest.approx(nominal.damping)
        assert model.actuator_forcerange[act, 1] == pytest.approx(nominal.torque_limit_nm)
        assert model.actuator_gainprm[act, 0] == pytest.approx(0.7 * nominal.kp)
        bus.set_torque(False)
        bus.close()
        summary = emu.summary()
    assert summary["servo_params"]["kp_scale"] == 0.7


def test_servo_params_need_physics(tmp_path: Path, capsys) -> None:
    params = tmp_path / "hidden.toml"
    params.write_text(HIDDEN.to_toml())
    assert main(["hw", "emulate", "--servo-params", str(params), "--seconds", "0.1"]) == 2
    assert "--physics" in capsys.readouterr().err


def test_evaluate_under_servo_params(tmp_path: Path, capsys) -> None:
    from sim2real.characters import character_dir

    policy = str(character_dir("spider") / "policy.json")
    params = tmp_path / "hidden.toml"
    params.write_text(HIDDEN.to_toml())
    base = ["evaluate", policy, "--trials", "1", "--seconds", "3", "--json"]
    assert main(base) == 0
    nominal = json.loads(capsys.readouterr().out)
    assert main([*base, "--servo-params", str(params)]) == 0
    hidden = json.loads(capsys.readouterr().out)
    assert hidden["servo_params"]["kp_scale"] == 0.7 and nominal["servo_params"] is None
    assert hidden["distance_mean_m"] < nominal["distance_mean_m"]
    bad = tmp_path / "bad.toml"
    bad.write_text("[servo]\nkp = 1\n")
    assert main([*base, "--servo-params", str(bad)]) == 2
    assert "unknown key" in capsys.readouterr().err
