"""The host side of the servo bridge: one ServoBus interface in SI units, two backends.

``types`` holds the ``ServoBus`` protocol and what it returns; ``register_bus`` the
register-level bus every backend shares (raw transfers, retries, Alert -> ServoFault),
``readings`` its raw reads in SI;
``provisioning`` configure, watchdog, indirect map, ids and zero offsets; ``health``
the servo check of ``hw check`` and the deploy pre-flight. ``DynamixelBus``
(``hal.dynamixel``) talks to real servos through ROBOTIS's dynamixel_sdk (or to the
virtual chain on a pty); ``MockBus`` (``hal.mock``) simulates servos in process. Rig
files are ``sim2real.rig`` (re-exported here) and tick/radian conversion is
``sim2real.servos.calibration``: the virtual chain reads both too. Imports the
standard library, dynamixel_sdk and pyserial only: no MuJoCo.
"""

from sim2real.hal.health import ServoCheck, check_servos, preflight
from sim2real.hal.types import (
    BusState,
    BusStats,
    ServoBus,
    ServoHealth,
    ServoInfo,
    TransferError,
    describe,
)
from sim2real.rig import RigConfig, RigJoint, load_rig
from sim2real.servos.calibration import JointCalibration

__all__ = [
    "BusState",
    "BusStats",
    "JointCalibration",
    "RigConfig",
    "RigJoint",
    "ServoBus",
    "ServoCheck",
    "ServoHealth",
    "ServoInfo",
    "TransferError",
    "check_servos",
    "describe",
    "load_rig",
    "preflight",
]
