"""An emulator per test on a stepped clock, and an unmodified dynamixel_sdk PortHandler on its pty.

The emulator's time moves only by ``emulator.step(seconds)``; its serving thread
answers packets at once, whatever the clock says.
"""

from __future__ import annotations

import select

import dynamixel_sdk as sdk
import pytest

from sim2real.emulator import protocol as p
from sim2real.emulator.server import Emulator
from sim2real.servos.clock import ManualClock


@pytest.fixture()
def emulator(rig):
    with Emulator(rig, clock=ManualClock()) as emu:
        yield emu
    assert emu.error is None, emu.error


def read_replies(port: sdk.PortHandler, timeout: float = 1.0) -> list[p.Packet]:
    """The status packets that arrive on ``port``: waits for the first, up to ``timeout`` [s].

    Waits on the port's descriptor, so it returns as soon as a whole packet is in.
    """
    reader, got = p.PacketReader(), []
    while not got and select.select([port.ser.fileno()], [], [], timeout)[0]:
        got = reader.feed(port.readPort(256))
    return got


class PatientPortHandler(sdk.PortHandler):
    """The SDK's PortHandler with a 200 ms latency allowance instead of 16 ms.

    The emulator runs in a thread of the test process, which a loaded shared machine
    can pause for longer than the SDK's ~34 ms packet timeout; these tests check what
    the servos answer, not how fast, so they wait longer rather than fail.
    """

    LATENCY_MS = 200.0

    def setPacketTimeout(self, packet_length):
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = self.tx_time_per_byte * packet_length + 2 * self.LATENCY_MS + 2.0


@pytest.fixture()
def port(emulator):
    handler = PatientPortHandler(emulator.path)
    assert handler.openPort() and handler.setBaudRate(1_000_000)
    yield handler
    handler.closePort()


@pytest.fixture()
def ph():
    return sdk.PacketHandler(2.0)
