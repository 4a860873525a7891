"""The status packet's error byte and Hardware Error Status, decoded in one place."""

from __future__ import annotations

from sim2real.servos import status


def test_error_code_drops_the_alert_flag() -> None:
    assert status.error_code(0x84) == status.DATA_RANGE_ERROR
    assert status.error_code(status.ACCESS_ERROR) == 0x07
    assert status.error_code(status.ALERT_BIT) == 0


def test_alert_is_bit_7_only() -> None:
    assert status.alert(0x80) and status.alert(0x87)
    assert not status.alert(0x7F) and not status.alert(0)


def test_status_error_text_names_every_code() -> None:
    assert status.status_error_text(0x87).startswith("access error")
    assert status.status_error_text(status.DATA_RANGE_ERROR) == "data range error"
    assert [status.status_error_text(c) for c in range(1, 8)] == list(status.STATUS_ERRORS.values())
    assert status.status_error_text(0x2A) == "unknown error"


def test_hardware_error_bits() -> None:
    assert status.decode_hardware_error(0) == []
    assert status.decode_hardware_error(status.OVERLOAD_BIT) == ["overload error"]
    both = status.OVERHEAT_BIT | status.VOLTAGE_BIT
    assert status.decode_hardware_error(both) == ["input voltage error", "overheating error"]
    masks = (
        status.VOLTAGE_BIT,
        status.OVERHEAT_BIT,
        status.ENCODER_BIT,
        status.SHOCK_BIT,
        status.OVERLOAD_BIT,
    )
    assert [1 << bit for bit in status.HARDWARE_ERROR_BITS] == list(masks)
