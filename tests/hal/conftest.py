"""Fixtures for the hardware side: the bundled rig, a deterministic MockBus."""

from __future__ import annotations

import pytest

from sim2real.hal.mock import MockBus
from sim2real.rig import RigConfig
from sim2real.servos.clock import ManualClock


@pytest.fixture()
def clock() -> ManualClock:
    return ManualClock()


@pytest.fixture()
def mock_bus(rig: RigConfig, clock: ManualClock) -> MockBus:
    bus = MockBus(rig=rig, clock=clock)
    bus.open()
    yield bus
    bus.close()
