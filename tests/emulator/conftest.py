"""An emulator per test, and an unmodified dynamixel_sdk PortHandler opened on its pty."""

from __future__ import annotations

import dynamixel_sdk as sdk
import pytest

from sim2real.emulator.server import Emulator
from sim2real.hal.rig import default_rig_path, load_rig


@pytest.fixture(scope="session")
def rig():
    return load_rig(default_rig_path())


@pytest.fixture()
def emulator(rig):
    with Emulator(rig) as emu:
        yield emu
    assert emu.error is None, emu.error


@pytest.fixture()
def port(emulator):
    handler = sdk.PortHandler(emulator.path)
    assert handler.openPort() and handler.setBaudRate(1_000_000)
    yield handler
    handler.closePort()


@pytest.fixture()
def ph():
    return sdk.PacketHandler(2.0)
