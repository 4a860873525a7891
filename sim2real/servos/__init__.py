"""Servo models as data: control tables (with SI scales), physical specs, status codes and
their texts (``status``), the state-block layout (``state_block``) and the firmware law
(``device``). Imports nothing of sim2real's.

Read by the host side (``sim2real.hal``), the simulator's servo model and the
virtual servo chain (``sim2real.emulator``) alike.
"""

from sim2real.servos.control_table import Access, Area, ControlTable, Register
from sim2real.servos.models import SERVO_MODELS, ServoModel, servo_model, servo_model_by_number
from sim2real.servos.specs import ServoSpec

__all__ = [
    "SERVO_MODELS",
    "Access",
    "Area",
    "ControlTable",
    "Register",
    "ServoModel",
    "ServoSpec",
    "servo_model",
    "servo_model_by_number",
]
