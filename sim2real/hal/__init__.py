"""The host side of the servo bridge: one ServoBus interface in SI units, two backends.

``DynamixelBus`` talks to real servos through ROBOTIS's dynamixel_sdk (or to the
virtual chain on a pty); ``MockBus`` simulates servos in process. Imports only
numpy-free standard library, dynamixel_sdk and pyserial: no MuJoCo.
"""

from sim2real.hal.bus import BusState, ServoBus, ServoHealth, ServoInfo
from sim2real.hal.calibration import JointCalibration
from sim2real.hal.rig import RigConfig, RigJoint, load_rig

__all__ = [
    "BusState",
    "JointCalibration",
    "RigConfig",
    "RigJoint",
    "ServoBus",
    "ServoHealth",
    "ServoInfo",
    "load_rig",
]
