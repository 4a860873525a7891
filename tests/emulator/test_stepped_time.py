"""The emulator's injected clock: stepped in tests, real in ``sim2real hw emulate``."""

from __future__ import annotations

import pytest

from sim2real.emulator.server import Emulator, Faults
from sim2real.servos.clock import ManualClock, MonotonicClock

OVERLOAD = 0x20


def test_without_its_loop_step_brings_the_faults_itself(rig) -> None:
    emu = Emulator(rig, faults=Faults(overload_at={7: 0.2}, unplug_at=0.5), clock=ManualClock())
    try:
        emu.step(0.15)
        assert emu.now() == 0.15 and emu.device(7).regs["hardware_error_status"] == 0
        emu.step(0.05)
        assert emu.device(7).regs["hardware_error_status"] == OVERLOAD
        assert not emu.unplugged
        emu.step(0.3)
        assert emu.unplugged and emu.master == -1
    finally:
        emu.close()


def test_a_stepped_emulator_stands_still_between_steps(emulator) -> None:
    device = emulator.device(1)
    ticks = device.regs["realtime_tick"]
    emulator.wait_until(0.0)  # the loop has run at bus time 0 ...
    assert device.regs["realtime_tick"] == ticks  # ... and the servos have not moved on
    emulator.step(0.125)
    assert device.regs["realtime_tick"] == ticks + 125


def test_the_default_clock_is_the_real_one(rig) -> None:
    with Emulator(rig) as emu:
        assert isinstance(emu.clock, MonotonicClock)
        emu.wait_until(0.05)  # returns once 50 ms have passed on their own
        assert emu.device(1).regs["realtime_tick"] >= 50
        with pytest.raises(TypeError, match="ManualClock"):
            emu.step(0.1)
    assert emu.error is None
