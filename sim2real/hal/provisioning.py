"""Setting servos up: configure, torque on in place, the Bus Watchdog, the indirect map,
ids, zero offsets.

Every function works on any ``ServoBus`` through its register methods, addressing
each item by its ``Register`` handle in the joint's model's table and converting
SI values to counts through the register's scale. Torque goes off first wherever an
EEPROM item is written (EEPROM items are writable only with torque off; e-Manual,
X-series control table), and turning torque off is verified by reading it back.
Torque goes on only through ``torque_on_in_place``: every Goal Position is first set
to where the servo stands, so torque-on moves no joint (the firmware keeps whatever
goal the register held: firmware_notes/resets-and-health.md).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from fractions import Fraction

from sim2real.errors import BusError, ConfigError, SafetyLimitExceeded
from sim2real.hal.types import ServoBus, describe
from sim2real.rig import RigJoint
from sim2real.servos.models import POSITION_MODE, XL430_W250
from sim2real.servos.state_block import INDIRECT_STATE
from sim2real.servos.status import error_code, status_error_text

#: Status Return Level 2: every instruction gets a status packet
STATUS_FOR_ALL = 2


def configure(bus: ServoBus, joints: Iterable[str] | None = None) -> None:
    """Write return delay, operating mode, Drive Mode 0, position limits, the PWM Limit
    (the rig's ``[safety] pwm_limit``: the torque ceiling), gains, the bus watchdog and
    the indirect map to every servo of the rig (or of ``joints``); torque goes off first
    and stays off."""
    rig = bus.rig
    chosen = rig.joints if joints is None else [rig.joint(n) for n in joints]
    bus.set_torque(False, [j.name for j in chosen])
    for joint in chosen:
        table = joint.model.table
        lo, hi = joint.limit_ticks
        delay = table["return_delay_time"]
        bus.write_register(
            joint.name, delay, delay.from_si(Fraction(rig.return_delay_us, 1_000_000))
        )
        bus.write_register(joint.name, table["operating_mode"], POSITION_MODE)
        # direction is applied on the host (calibration), never in Drive Mode. Homing
        # Offset is left alone: the zeros in the rig file were measured with it, so writing
        # it would move them; `hw calibrate` refuses a non-zero one, `hw check` reports it
        bus.write_register(joint.name, table["drive_mode"], 0)
        pwm_limit = rig.safety.pwm_limit_counts(joint.model)
        bus.write_register(joint.name, table["pwm_limit"], pwm_limit)
        bus.write_register(joint.name, table["min_position_limit"], lo)
        bus.write_register(joint.name, table["max_position_limit"], hi)
        bus.write_register(joint.name, table["status_return_level"], STATUS_FOR_ALL)
        write_ram_settings(bus, joint.name)


def write_ram_settings(bus: ServoBus, joint: str) -> None:
    """Gains, profile, watchdog and indirect map of one servo: the RAM items a reboot
    resets."""
    gains = bus.rig.gains
    table = bus.rig.joint(joint).model.table
    bus.write_register(joint, table["position_p_gain"], gains.position_p)
    bus.write_register(joint, table["position_i_gain"], gains.position_i)
    bus.write_register(joint, table["position_d_gain"], gains.position_d)
    bus.write_register(joint, table["profile_velocity"], gains.profile_velocity)
    bus.write_register(joint, table["profile_acceleration"], gains.profile_acceleration)
    rearm_watchdog(bus, [joint])
    # map Hardware Error Status, the state block and Bus Watchdog into Indirect Data
    bus.write_registers(
        joint, table["indirect_address_1"], INDIRECT_STATE, label="indirect addresses"
    )


def torque_on_in_place(bus: ServoBus, should_stop: Callable[[], bool] | None = None) -> bool:
    """Torque on without moving a joint: Goal Position = Present Position first.

    Every servo's Present Position is read and checked against its joint's limits (the
    Position Limits ``configure`` wrote), then written to its Goal Position (one write
    each, with a status) and read back; only then does torque go on, in one sync write.
    ``should_stop`` is asked before each servo and before torque on.

    Returns:
        True once torque is on; False when ``should_stop`` said stop (torque stays off).

    Raises:
        SafetyLimitExceeded: a joint stands outside its limits (the servo would refuse
            that goal with a Data Range Error); it names every such servo, nothing is
            written.
        BusError: a Goal Position did not read back as written.
    """
    stop = should_stop or (lambda: False)
    present: dict[str, int] = {}
    for joint in bus.rig.joints:
        if stop():
            return False
        present[joint.name] = bus.read_register(joint.name, joint.model.table["present_position"])
    outside = [j for j in bus.rig.joints if not _inside(j.limit_ticks, present[j.name])]
    if outside:
        raise SafetyLimitExceeded(
            "; ".join(_outside_text(j, present[j.name]) for j in outside)
            + ". Torque on would need a Goal Position there, which the servo refuses. With "
            "torque off, move the joint(s) inside the limits by hand and start again (or "
            "check the rig file's zero_ticks: `sim2real hw calibrate`).",
            servo_id=outside[0].servo_id,
        )
    for joint in bus.rig.joints:
        if stop():
            return False
        goal = joint.model.table["goal_position"]
        bus.write_register(joint.name, goal, present[joint.name])
        back = bus.read_register(joint.name, goal)
        if back != present[joint.name]:
            raise BusError(
                f"{describe(joint, joint.servo_id)}: Goal Position reads {back} after "
                f"{present[joint.name]} was written; torque stays off. Run `sim2real hw check`",
                servo_id=joint.servo_id,
            )
    if stop():
        return False
    bus.set_torque(True)
    return True


def _inside(limits: tuple[int, int], ticks: int) -> bool:
    return limits[0] <= ticks <= limits[1]


def _outside_text(joint: RigJoint, ticks: int) -> str:
    lo, hi = joint.limit_ticks
    angle = joint.calibration.ticks_to_rad(ticks)
    return (
        f"{describe(joint, joint.servo_id)} stands at {angle:.3f} rad ({ticks} ticks), "
        f"outside its limits [{joint.min_rad}, {joint.max_rad}] rad ({lo}..{hi} ticks)"
    )


def rearm_watchdog(bus: ServoBus, joints: Iterable[str]) -> None:
    """Clear an expired Bus Watchdog (write 0) and arm it again (the rig's watchdog_ms)."""
    seconds = Fraction(bus.rig.watchdog_ms, 1000)
    for name in joints:
        register = bus.rig.joint(name).model.table["bus_watchdog"]
        bus.write_register(name, register, 0)
        bus.write_register(name, register, register.from_si(seconds))


def torque_off_verified(bus: ServoBus) -> None:
    """Torque off on every servo, then Torque Enable read back from each.

    Raises:
        BusError: naming the servos whose torque is still on.
    """
    bus.set_torque(False)
    still_on = [
        j for j in bus.rig.joints if bus.read_register(j.name, j.model.table["torque_enable"])
    ]
    if still_on:
        raise BusError("torque still on: " + ", ".join(describe(j, j.servo_id) for j in still_on))


#: how long a rebooted servo may take to answer again [s] (the virtual chain's BOOT_S is
#: 0.5 s; the e-Manual gives no figure), and the most pings spent waiting for it
BOOT_WAIT_S, BOOT_WAIT_PINGS = 3.0, 200


def await_answer(
    bus: ServoBus, servo_id: int, clock: Callable[[], float], what: str = "its reboot"
) -> float:
    """Ping ``servo_id`` until it answers (it is silent while it boots), for at most
    ``BOOT_WAIT_S`` on ``clock`` [s] or ``BOOT_WAIT_PINGS`` pings.

    Returns:
        How long it took to answer [s], on ``clock``.

    Raises:
        BusError: it did not come back, naming the servo (and its joint, from the rig).
    """
    start = clock()
    for _ in range(BOOT_WAIT_PINGS):
        if bus.answers(servo_id):
            return clock() - start
        if clock() - start > BOOT_WAIT_S:
            break
    raise BusError(
        f"{describe(bus.rig.by_id(servo_id), servo_id)} did not answer within "
        f"{BOOT_WAIT_S:g} s of {what}; check its power and cable, then `sim2real hw scan "
        "--all-bauds`",
        servo_id=servo_id,
    )


def await_boot(bus: ServoBus, joint: str, clock: Callable[[], float]) -> float:
    """After a REBOOT: ``await_answer`` for the joint's servo; how long it took [s]."""
    return await_answer(bus, bus.rig.joint(joint).servo_id, clock)


def reboot_servo(bus: ServoBus, joint: str) -> int:
    """Reboot one servo (``ServoBus.reboot``: it waits for the boot and restores the RAM
    settings); its Hardware Error Status read back after."""
    bus.reboot(joint)
    return bus.read_register(joint, bus.rig.joint(joint).model.table["hardware_error_status"])


#: pings before a servo id counts as silent (one lost to a host pause of 30-80 ms on a
#: shared machine, or to a servo still busy with its EEPROM write, is not silence)
ID_PING_ATTEMPTS = 4


def answers_within(bus: ServoBus, servo_id: int, attempts: int = ID_PING_ATTEMPTS) -> bool:
    """Whether ``servo_id`` answers one of ``attempts`` pings."""
    return any(bus.answers(servo_id) for _ in range(attempts))


def write_id(bus: ServoBus, from_id: int, to_id: int) -> None:
    """Write the ID register of ``from_id`` (torque must be off) and check ``to_id`` answers.

    Which id the status of that write bears, the e-Manual does not say for the X-series
    (the RX-28 manual's example answers from the old one; the virtual chain answers from
    the new one, the unkind case). dynamixel_sdk's writeTxRx takes only a status from the
    id it wrote to, so a status from the new id reads as "no status packet": a failed
    transfer is taken as "maybe written", and the ping of ``to_id`` decides
    (firmware_notes/ids-and-baud.md).

    Raises:
        BusError: the servo refused the write (its status error), or ``to_id`` is silent.
    """
    register = XL430_W250.table["id"]  # the same address on every X servo
    try:
        error = bus.poke(from_id, register, to_id)
    except BusError:
        error = 0  # no status taken: the ping below tells
    if error_code(error):
        raise BusError(
            f"servo id {from_id}: writing id = {to_id} refused (status 0x{error:02x}: "
            f"{status_error_text(error)})",
            servo_id=from_id,
        )
    if not answers_within(bus, to_id):
        raise BusError(
            f"servo id {to_id} does not answer after servo id {from_id} was given that id; "
            "run `sim2real hw scan --all-bauds`",
            servo_id=from_id,
        )


def torque_off_id(bus: ServoBus, servo_id: int) -> None:
    """Torque off on one servo by id, read back (before an EEPROM write).

    Raises:
        BusError: it refused, or Torque Enable still reads 1.
    """
    register = XL430_W250.table["torque_enable"]
    error = bus.poke(servo_id, register, 0)
    if error_code(error) or bus.peek(servo_id, register):
        raise BusError(
            f"{describe(bus.rig.by_id(servo_id), servo_id)}: torque does not go off "
            f"(status 0x{error:02x}); check its power, then `sim2real hw reboot --id {servo_id}`",
            servo_id=servo_id,
        )


def change_id(bus: ServoBus, from_id: int, to_id: int) -> None:
    """Give the servo ``from_id`` the id ``to_id`` (its torque goes off: ID is in EEPROM).

    Raises:
        BusError: ``from_id`` does not answer, refuses, or ``to_id`` is silent after.
        ConfigError: a servo already answers to ``to_id``.
    """
    if not answers_within(bus, from_id):
        raise BusError(f"servo id {from_id} does not answer; run `sim2real hw scan`")
    if from_id == to_id:
        return
    if answers_within(bus, to_id):
        raise ConfigError(f"--to {to_id}: a servo with that id is already on the bus")
    torque_off_id(bus, from_id)
    write_id(bus, from_id, to_id)


@dataclass(frozen=True)
class ZeroReading:
    """One joint's servo read in the neutral stance: its new zero offset.

    Attributes:
        old_ticks, new_ticks: the rig file's zero_ticks before and as measured [pulse].
        change_rad: how far the new zero lies from the old one [rad] (servo frame).
    """

    joint: str
    servo_id: int
    old_ticks: int
    new_ticks: int
    change_rad: float


def read_zero_offsets(bus: ServoBus) -> list[ZeroReading]:
    """Present Position of every servo, as the zero offsets of a new rig file."""
    readings = []
    for joint in bus.rig.joints:
        ticks = bus.read_register(joint.name, joint.model.table["present_position"])
        cal = joint.calibration
        change = (ticks - cal.zero_ticks) * cal.rad_per_tick
        readings.append(ZeroReading(joint.name, joint.servo_id, cal.zero_ticks, ticks, change))
    return readings
