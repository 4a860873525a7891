"""What a servo's replies say: the status packet's error byte, and Hardware Error Status.

The error byte of every Protocol 2.0 status packet carries a status error number in
bits 0-6 and the Alert flag in bit 7: Alert is set while a hardware error is latched
(the servo has shut down; its torque is off until REBOOT), whatever the instruction.
Hardware Error Status (address 70, and the Shutdown mask at address 63) is a bit field.
Sources: ROBOTIS e-Manual, "DYNAMIXEL Protocol 2.0" (Status Packet, Error field) and
the X-series control table (Hardware Error Status, Shutdown).
"""

from __future__ import annotations

#: bit 7 of the status error byte: a hardware error is latched
ALERT_BIT = 0x80
#: bits 0-6 of the status error byte: the status error number
ERROR_CODE_MASK = 0x7F

#: status error numbers
RESULT_FAIL, INSTRUCTION_ERROR, CRC_ERROR = 0x01, 0x02, 0x03
DATA_RANGE_ERROR, DATA_LENGTH_ERROR, DATA_LIMIT_ERROR, ACCESS_ERROR = 0x04, 0x05, 0x06, 0x07

STATUS_ERRORS = {
    RESULT_FAIL: "result fail",
    INSTRUCTION_ERROR: "instruction error",
    CRC_ERROR: "CRC error",
    DATA_RANGE_ERROR: "data range error",
    DATA_LENGTH_ERROR: "data length error",
    DATA_LIMIT_ERROR: "data limit error",
    ACCESS_ERROR: "access error (EEPROM is locked while torque is on, or the item is read-only)",
}

#: Hardware Error Status / Shutdown bits (addresses 70 and 63)
VOLTAGE_BIT, OVERHEAT_BIT, ENCODER_BIT = 0x01, 0x04, 0x08
SHOCK_BIT, OVERLOAD_BIT = 0x10, 0x20
HARDWARE_ERROR_BITS = {
    0: "input voltage error",
    2: "overheating error",
    3: "motor encoder error",
    4: "electrical shock error",
    5: "overload error",
}


def error_code(error_byte: int) -> int:
    """The status error number of a status packet's error byte (the Alert flag dropped)."""
    return int(error_byte) & ERROR_CODE_MASK


def alert(error_byte: int) -> bool:
    """Whether a status packet's error byte carries the Alert flag."""
    return bool(int(error_byte) & ALERT_BIT)


def status_error_text(error_byte: int) -> str:
    """What the status error number of ``error_byte`` means (``"unknown error"`` if new)."""
    return STATUS_ERRORS.get(error_code(error_byte), "unknown error")


def decode_hardware_error(bits: int) -> list[str]:
    """Names of the errors set in a Hardware Error Status byte."""
    return [name for bit, name in HARDWARE_ERROR_BITS.items() if bits & (1 << bit)]
