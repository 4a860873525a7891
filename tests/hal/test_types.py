"""The ServoBus protocol is complete: both backends have every member, callers need no more."""

from __future__ import annotations

import pytest

from sim2real.hal.dynamixel import DynamixelBus
from sim2real.hal.health import check_servos
from sim2real.hal.mock import MockBus
from sim2real.hal.types import describe
from tests.hal.fake_port import FakeChain, FakePort
from tests.hal.protocol_only import PROTOCOL_MEMBERS, ProtocolOnly


def test_the_protocol_names_what_the_deploy_loop_and_hw_call() -> None:
    assert {
        "read_errors",
        "fault_from_errors",
        "torque_states",
        "stats",
        "rearm_watchdog",
        "read_register",
        "write_register",
        "peek",
        "poke",
        "answers",
    } <= PROTOCOL_MEMBERS


@pytest.mark.parametrize("backend", ["mock", "dynamixel"])
def test_every_backend_has_every_member(rig, backend) -> None:
    if backend == "mock":
        bus = MockBus(rig=rig)
    else:
        bus = DynamixelBus(rig=rig, port_handler=FakePort(FakeChain(rig)))
    missing = [name for name in PROTOCOL_MEMBERS if not hasattr(bus, name)]
    assert missing == []


def test_the_view_refuses_what_the_protocol_lacks(mock_bus) -> None:
    view = ProtocolOnly(mock_bus)
    with pytest.raises(AttributeError, match="not part of the ServoBus protocol"):
        view.missing()
    assert len(check_servos(view)) == len(mock_bus.rig.joints)


def test_describe_names_id_and_joint(rig) -> None:
    assert describe(rig.joint("L4_yaw"), 7) == "servo id 7 (L4_yaw)"
    assert describe(None, 99) == "servo id 99"
