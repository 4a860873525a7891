"""Fixtures for the hardware side: the bundled rig, a deterministic MockBus."""

from __future__ import annotations

import pytest

from sim2real.hal.mock import ManualClock, MockBus
from sim2real.hal.rig import RigConfig, default_rig_path, load_rig


@pytest.fixture(scope="session")
def rig() -> RigConfig:
    return load_rig(default_rig_path())


@pytest.fixture()
def clock() -> ManualClock:
    return ManualClock()


@pytest.fixture()
def mock_bus(rig: RigConfig, clock: ManualClock) -> MockBus:
    bus = MockBus(rig=rig, clock=clock)
    bus.open()
    yield bus
    bus.close()
