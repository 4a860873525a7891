"""Emulator faults, MuJoCo physics in the loop, and the real backend against the emulator.

The emulators in a test's own process run on a stepped clock (``emu.step``); the one
in a separate process runs in real time, as ``sim2real hw emulate`` does.
"""

from __future__ import annotations

import json
import time

import dynamixel_sdk as sdk
import pytest

from sim2real.cli import main
from sim2real.emulator.process import EmulatorProcess
from sim2real.emulator.server import Emulator, Faults
from sim2real.errors import BusError
from sim2real.hal.dynamixel import DynamixelBus
from sim2real.rig import default_rig_path
from sim2real.servos.clock import ManualClock


def _bus(rig, emu) -> DynamixelBus:
    bus = DynamixelBus(rig=rig, port_name=emu.path)
    bus.open()
    return bus


def test_hw_check_passes_against_the_emulator(rig, capsys) -> None:
    with Emulator(rig, clock=ManualClock()) as emu:
        assert (
            main(["hw", "check", "--rig", str(default_rig_path()), "--port", emu.path, "--json"])
            == 0
        )
    report = json.loads(capsys.readouterr().out)
    assert report["ok"] and all(s["present"] and s["ok"] for s in report["servos"])


def test_dropped_replies_name_the_servo(rig) -> None:
    with Emulator(rig, faults=Faults(drop_ids={11}), clock=ManualClock()) as emu:
        bus = _bus(rig, emu)
        with pytest.raises(BusError, match=r"servo id 11 \(R2_yaw\)"):
            bus.read_state()
        assert bus.stats.retries >= bus.retries
        bus.close()


def test_corrupted_replies_are_detected(rig) -> None:
    with Emulator(rig, faults=Faults(corrupt_probability=1.0), clock=ManualClock()) as emu:
        port = sdk.PortHandler(emu.path)
        port.openPort()
        _, result, _ = sdk.PacketHandler(2.0).ping(port, 1)
        assert result == sdk.COMM_RX_CORRUPT
        port.closePort()
        assert emu.stats["corrupted"] >= 1


def test_overload_at_a_given_time(rig) -> None:
    with Emulator(rig, faults=Faults(overload_at={7: 0.2}), clock=ManualClock()) as emu:
        bus = _bus(rig, emu)
        emu.step(0.19)
        assert all(h.hardware_error == 0 for h in bus.read_health())
        emu.step(0.02)
        health = {h.servo_id: h for h in bus.read_health()}
        assert health[7].errors == ["overload error"]
        assert sum(1 for h in health.values() if h.hardware_error) == 1
        bus.close()


def test_unplug_makes_the_bus_fail_with_a_clear_error(rig) -> None:
    with Emulator(rig, faults=Faults(unplug_at=0.2), clock=ManualClock()) as emu:
        bus = _bus(rig, emu)
        emu.step(0.19)
        bus.read_state()
        assert not emu.unplugged
        emu.step(0.02)
        assert emu.unplugged
        with pytest.raises(BusError):
            bus.read_state()
        bus.close()


def _hold_until(emu, bus, joint: str, target: float, seconds: float = 5.0):
    """Send ``joint``'s target at 50 Hz until it reads within 0.05 rad (or ``seconds`` pass)."""
    for _ in range(round(seconds / 0.02)):
        bus.write_targets({joint: target})
        state = bus.read_state()  # once it is answered, the targets are in
        if abs(state.position[joint] - target) <= 0.05:
            break
        emu.step(0.02)
    return state


def test_physics_moves_the_simulated_joint(rig) -> None:
    with Emulator(rig, physics=True, clock=ManualClock()) as emu:
        bus = _bus(rig, emu)
        bus.configure()
        bus.set_torque(True)
        state = _hold_until(emu, bus, "L1_pitch", 0.6)
        assert state.position["L1_pitch"] == pytest.approx(0.6, abs=0.05)
        physics = emu.physics
        qadr = physics.model.jnt_qposadr[physics.model.joint("L1_pitch").id]
        assert physics.data.qpos[qadr] == pytest.approx(state.position["L1_pitch"], abs=0.02)
        mirrored = rig.joint("R1_pitch")
        # direction -1: the servo turns the other way
        state = _hold_until(emu, bus, "R1_pitch", 0.5)
        servo_ticks = emu.device(mirrored.servo_id).regs["present_position"]
        assert servo_ticks < mirrored.calibration.zero_ticks
        assert state.position["R1_pitch"] == pytest.approx(0.5, abs=0.05)
        bus.set_torque(False)
        bus.close()
        summary = emu.summary()
    assert summary["upright"] and abs(summary["distance_m"]) < 0.05


@pytest.mark.slow
def test_sync_write_and_read_sustain_200_hz_in_a_separate_process(rig) -> None:
    """2 s at 200 Hz against `sim2real hw emulate` with no failed transfer.

    The rate itself is reported by `sim2real hw bus-bench`, not asserted here.
    """
    with EmulatorProcess(default_rig_path()) as emu:
        bus = _bus(rig, emu)
        period, cycles = 1.0 / 200.0, 400
        start = time.monotonic()
        for k in range(cycles):
            bus.write_targets({name: 0.0 for name in rig.joint_names})
            bus.read_state()
            delay = start + (k + 1) * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
        bus.close()
    assert bus.stats.failures == 0
    assert emu.summary["packets"] >= 2 * cycles
