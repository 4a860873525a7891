"""open_bus: one way to a bus of any kind, closed (and the virtual chain stopped) on exit."""

from __future__ import annotations

import pytest

from sim2real.connect import EmulatorOptions, open_bus
from sim2real.errors import BusError
from sim2real.hal.dynamixel import DynamixelBus
from sim2real.hal.mock import MockBus, MockFaults
from sim2real.servos.clock import ManualClock


def test_mock_servos_with_faults(rig) -> None:
    faults = MockFaults(missing_ids=frozenset({3}), overload_ids=(7,), timeout_ids=(12,))
    with open_bus(rig, mock=True, mock_faults=faults, clock=ManualClock()) as bus:
        assert isinstance(bus, MockBus) and bus.is_open
        assert bus.ping("L2_yaw") is None  # id 3
        assert bus.servo("L4_yaw").regs["hardware_error_status"] == 0x20  # id 7
        assert bus.ping("R2_pitch") is None  # id 12: its next 50 transfers time out
    assert not bus.is_open


def test_mock_faults_need_the_mock(rig) -> None:
    with (
        pytest.raises(ValueError, match="mock faults need the mock bus"),
        open_bus(rig, mock_faults=MockFaults()),
    ):
        pass


def test_a_port_that_does_not_exist(rig) -> None:
    with (
        pytest.raises(BusError, match=r"/dev/ttyDOESNOTEXIST.*--mock"),
        open_bus(rig, port="/dev/ttyDOESNOTEXIST"),
    ):
        pass


def test_the_virtual_chain_is_started_and_stopped(rig) -> None:
    chain = EmulatorOptions()
    with open_bus(rig, emulator=chain) as bus:
        assert isinstance(bus, DynamixelBus) and bus.is_open
        assert [s.servo_id for s in bus.scan()] == list(rig.ids)
        assert set(bus.read_state().position) == set(rig.joint_names)
        assert chain.summary == {}
    assert not bus.is_open
    assert chain.summary["path"] == bus.port_name  # the chain's final report: it stopped


def test_the_chain_stops_when_the_body_raises(rig) -> None:
    chain = EmulatorOptions()
    with pytest.raises(RuntimeError, match="boom"), open_bus(rig, emulator=chain) as bus:
        raise RuntimeError("boom")
    assert not bus.is_open and chain.summary["path"].startswith("/dev/")
