"""How fast a bus sustains the deploy loop's traffic, measured and from first principles.

``bus_limit_hz(rig)`` is the wire's own limit: one cycle of the deploy loop is one
SYNC_WRITE of every goal position plus one SYNC_READ of every state block, at 10
bits per byte (8N1), each servo waiting its return delay before it answers::

    sync write   14 + n (1 + 4) bytes       (header, id, length, instruction, address,
    sync read    14 + n bytes                data length, CRC: 14 bytes of framing)
    n replies    n (11 + state) bytes       (framing 11 = header 4, id, length 2,
                                             instruction, error, CRC 2)

``measure_cycles(bus, ...)`` runs those cycles for real, paced at a rate (or as fast
as the bus goes), and reports rate, cycle times, retries and failures. It never
moves a joint: it reads every present position first and writes those (clamped into
the rig's limits) as the goals of every cycle. It also reads each servo's Return
Delay Time and says how many state bytes its reads carried (16 through the
indirect block after ``configure``, else the 10 of the plain state block), so that
``bus_limit_hz`` can be computed for the traffic it really sent.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from sim2real.errors import BusError, ConfigError, SafetyLimitExceeded
from sim2real.hal.types import ServoBus, describe
from sim2real.rig import RigConfig
from sim2real.servos.models import XL430_W250
from sim2real.servos.state_block import INDIRECT_STATE, STATE_BLOCK

#: bytes of Goal Position per servo in the sync write (4)
GOAL_BYTES = XL430_W250.table["goal_position"].size
#: bytes of state per servo in the sync read, through the indirect block: Hardware
#: Error Status 1 + Present Load/Current 2 + Present Velocity 4 + Present Position 4 +
#: Bus Watchdog 1 + Torque Enable 1 + Present Input Voltage 2 + Present Temperature 1 (16)
STATE_BYTES = len(INDIRECT_STATE)


def cycle_bytes(n_servos: int, goal_bytes: int = GOAL_BYTES, state_bytes: int = STATE_BYTES) -> int:
    """Bytes on the wire for one write-all + read-all cycle (Protocol 2.0)."""
    write = 14 + n_servos * (1 + goal_bytes)
    request = 14 + n_servos
    replies = n_servos * (11 + state_bytes)
    return write + request + replies


def bus_limit_hz(
    rig: RigConfig,
    state_bytes: int = STATE_BYTES,
    return_delays_us: Sequence[float] | None = None,
) -> float:
    """The most cycles per second the rig's bus can carry [Hz] (wire and return delays).

    Args:
        state_bytes: bytes of state per servo in the sync read (the deploy loop's 16).
        return_delays_us: each servo's Return Delay Time [us]; default the rig file's.
    """
    n = len(rig.joint_names)
    delays = return_delays_us if return_delays_us is not None else [rig.return_delay_us] * n
    wire = 10.0 * cycle_bytes(n, state_bytes=state_bytes) / rig.baud
    return 1.0 / (wire + sum(delays) * 1e-6)


def check_rate_fits_bus(rig: RigConfig, control_dt: float, policy: str) -> None:
    """Refuse a policy whose control rate the rig's bus cannot carry: every cycle would
    overrun and the loop would skip cycles, running the policy slower than it was made
    for. The limit is the wire's (``bus_limit_hz``), an upper bound: the host's own time
    per cycle comes on top.

    Args:
        control_dt: the policy's control period [s].
        policy: the policy's file, named in the error.

    Raises:
        ConfigError: ``bus_limit_hz(rig)`` is below ``1 / control_dt``.
    """
    rate_hz, limit_hz = 1.0 / control_dt, bus_limit_hz(rig)
    if limit_hz >= rate_hz:
        return
    n = len(rig.joint_names)
    raise ConfigError(
        f"{rig.path}: baud = {rig.baud} (return_delay_us = {rig.return_delay_us}) carries at "
        f"most {limit_hz:.0f} cycles/s of its {n} servos ({cycle_bytes(n)} bytes a cycle), "
        f"below the {rate_hz:g} Hz of {policy}: every cycle would overrun. Set the servos "
        "to 1 Mbps (`sim2real hw set-baud --id N --to 1000000`, or `hw setup-rig`), "
        "write baud = 1000000 in the rig file, and lower return_delay_us if it is set"
    )


def hold_targets(bus: ServoBus, rig: RigConfig) -> dict[str, float]:
    """Every joint's present position [rad]: goals that move nothing.

    A reading up to a tick outside the rig's limits is taken as on the limit.

    Raises:
        SafetyLimitExceeded: a joint stands outside its limits. Its goal could only be
            the limit, which would move it if its torque is on; it names the servo.
    """
    position = bus.read_state().position
    targets = {}
    for joint in rig.joints:
        angle, tick = position[joint.name], joint.calibration.rad_per_tick
        if not joint.min_rad - tick <= angle <= joint.max_rad + tick:
            raise SafetyLimitExceeded(
                f"{describe(joint, joint.servo_id)} stands at {angle:.3f} rad, outside its "
                f"limits [{joint.min_rad}, {joint.max_rad}] rad: the bench would have to "
                "move it. Turn torque off (`sim2real hw torque-off`), move it inside by "
                "hand, or check the rig file's zero_ticks (`sim2real hw calibrate`).",
                servo_id=joint.servo_id,
            )
        targets[joint.name] = min(joint.max_rad, max(joint.min_rad, angle))
    return targets


def return_delays_us(bus: ServoBus, rig: RigConfig) -> dict[str, float]:
    """Each servo's Return Delay Time [us], read from it."""
    delays = {}
    for joint in rig.joints:
        register = joint.model.table["return_delay_time"]
        delays[joint.name] = round(register.to_si(bus.read_register(joint.name, register)) * 1e6, 3)
    return delays


def measure_cycles(bus: ServoBus, rig: RigConfig, rate: float, seconds: float) -> dict[str, Any]:
    """Write every goal and read every state of an open ``bus``, ``rate`` times a second,
    for ``seconds``.

    The goals are the present positions read at the start (``hold_targets``): the
    bench never moves a joint. A ``rate`` of 0 runs the cycles back to back (the bus's
    own top speed).
    """
    period = 1.0 / rate if rate > 0 else 0.0
    targets = hold_targets(bus, rig)
    delays = return_delays_us(bus, rig)
    indirect = bool(getattr(bus, "indirect_state", False))
    durations, late = [], 0
    failures = 0
    start = time.monotonic()
    k = 0
    while time.monotonic() - start < seconds:
        began = time.monotonic()
        try:
            bus.write_targets(targets)
            bus.read_state()
        except BusError:
            failures += 1
        durations.append(time.monotonic() - began)
        k += 1
        if period:
            delay = start + k * period - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            else:
                late += 1
    elapsed = time.monotonic() - start
    ordered = sorted(durations)
    return {
        "cycles": k,
        "seconds": elapsed,
        "rate_hz": k / elapsed,
        "cycle_mean_ms": 1000 * sum(durations) / len(durations),
        "cycle_p99_ms": 1000 * ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))],
        "late_cycles": late,
        "retries": bus.stats.retries,
        "failures": failures,  # cycles whose transfers failed after their retries
        "targets_rad": targets,  # what every cycle wrote: the positions read at the start
        "return_delay_us": delays,
        "state_bytes": STATE_BYTES if indirect else STATE_BLOCK[1],
    }
