"""The host side of the servo bridge: one ServoBus interface in SI units, two backends.

``DynamixelBus`` talks to real servos through ROBOTIS's dynamixel_sdk (or to the
virtual chain on a pty); ``MockBus`` simulates servos in process. Rig files are
``sim2real.rig`` (re-exported here) and tick/radian conversion is
``sim2real.servos.calibration``: the virtual chain reads both too. Imports the
standard library, dynamixel_sdk and pyserial only: no MuJoCo.
"""

from sim2real.hal.bus import BusState, ServoBus, ServoHealth, ServoInfo
from sim2real.rig import RigConfig, RigJoint, load_rig
from sim2real.servos.calibration import JointCalibration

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
