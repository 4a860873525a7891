"""``sim2real hw``: the tools a builder uses while putting a servo rig together.

Every command takes ``--mock`` to run against in-process MockBus servos instead of
a serial port; ``--mock-fault KIND:ID`` (repeatable) injects a fault into them:
``missing:ID`` (the servo never answers), ``overload:ID`` (hardware error, torque
off until reboot), ``timeout:ID`` (its next 50 transfers time out),
``model:ID=NAME`` (the servo is another model, e.g. ``model:3=XM430-W350``).
Torque is turned off in ``finally`` by every command that may have turned it on.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from sim2real.connect import EmulatorOptions, open_bus
from sim2real.errors import ConfigError
from sim2real.hal.health import ServoCheck, check_servos
from sim2real.hal.mock import MockFaults
from sim2real.hal.provisioning import (
    change_id,
    read_zero_offsets,
    reboot_servo,
    torque_off_verified,
)
from sim2real.hal.types import ServoBus, ServoHealth, describe
from sim2real.rig import MAX_ID, RigConfig, bare_rig, default_rig_path, load_rig, rig_to_toml
from sim2real.servos.models import BAUD_RATES

FAULT_HELP = (
    "with --mock: inject a fault, KIND:ID with KIND missing, overload, timeout, or "
    "model:ID=NAME (repeatable)"
)


def add_hw_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``sim2real hw ...`` on the top-level subparsers."""
    hw = sub.add_parser(
        "hw",
        help="servo rig tools: scan, check, calibrate, set-id, configure, monitor, torque-off",
        description="Tools for building and checking a Dynamixel servo rig. Every command "
        "takes --mock to run against simulated servos; --mock-fault injects faults.",
    )
    cmds = hw.add_subparsers(dest="hw_command", metavar="HW_COMMAND", required=True)

    def common(parser: argparse.ArgumentParser, rig: bool = True) -> None:
        if rig:
            parser.add_argument(
                "--rig",
                type=Path,
                default=None,
                help="rig file (default: the bundled hardware/spider_rig.toml)",
            )
        parser.add_argument("--port", default=None, help="serial device (default: the rig's)")
        parser.add_argument(
            "--baud", type=int, default=None, help="bit/s (default: the rig's, 1000000)"
        )
        parser.add_argument("--mock", action="store_true", help="simulated servos, no hardware")
        parser.add_argument(
            "--mock-fault", action="append", default=[], metavar="KIND:ID", help=FAULT_HELP
        )

    scan = cmds.add_parser("scan", help="find servos: ids, models, firmware")
    common(scan, rig=False)
    scan.add_argument(
        "--all-bauds", action="store_true", help="try every Dynamixel baud rate, not just --baud"
    )
    scan.add_argument("--json", action="store_true", help="print JSON")

    check = cmds.add_parser(
        "check",
        help="every servo present, right model, voltage/temperature/errors fine",
        description="Exit status 0 only when every servo of the rig is present, is the "
        "rig's model and is healthy.",
    )
    common(check)
    check.add_argument("--json", action="store_true", help="print one JSON object")

    calibrate = cmds.add_parser(
        "calibrate",
        help="measure zero offsets in the neutral stance, write a new rig file",
        description="Turns torque off so you can move the legs by hand into the neutral "
        "stance (the model's home pose: all joint angles 0), reads every servo, and writes "
        "the readings as zero_ticks into a new rig file.",
    )
    common(calibrate)
    calibrate.add_argument("-o", "--out", type=Path, required=True, help="new rig file")
    calibrate.add_argument(
        "--yes",
        action="store_true",
        help="do not wait for Enter (the rig is already in its stance)",
    )
    calibrate.add_argument("--force", action="store_true", help="overwrite --out")

    set_id = cmds.add_parser("set-id", help="change one servo's id (connect it alone)")
    common(set_id, rig=False)
    set_id.add_argument("--from", dest="from_id", type=int, required=True, help="current id")
    set_id.add_argument("--to", dest="to_id", type=int, required=True, help="new id (0..252)")

    configure = cmds.add_parser(
        "configure", help="write return delay, mode, limits, gains, watchdog to every servo"
    )
    common(configure)

    monitor = cmds.add_parser("monitor", help="live table of positions, load, temperature")
    common(monitor)
    monitor.add_argument("--seconds", type=float, default=None, help="stop after X s")
    monitor.add_argument("--rate", type=float, default=10.0, help="refreshes per second (10)")

    torque_off = cmds.add_parser("torque-off", help="turn every servo's torque off")
    common(torque_off)

    emulate = cmds.add_parser(
        "emulate",
        help="a virtual servo chain on a pseudo-terminal (prints its device path first)",
        description="Emulate the rig's servos, byte for byte (Protocol 2.0), on a pty. The "
        "first line printed is the device path to pass as --port; a JSON summary is printed "
        "when it stops (Ctrl-C, SIGTERM, --seconds or an unplug).",
    )
    emulate.add_argument(
        "--rig",
        type=Path,
        default=None,
        help="rig file (default: the bundled hardware/spider_rig.toml)",
    )
    emulate.add_argument(
        "--physics",
        action="store_true",
        help="move the servos by a MuJoCo simulation of the rig's character",
    )
    emulate.add_argument("--terrain", default="flat", help="terrain of the physics (flat)")
    emulate.add_argument(
        "--servo-params",
        type=Path,
        default=None,
        metavar="FILE",
        help="with --physics: a servo-parameter file (TOML [servo]: kp_scale, kv_scale, "
        "damping_scale, friction_scale, latency_s) that makes the servos differ from "
        "sim2real's servo model, as a real rig's do",
    )
    emulate.add_argument(
        "--wire-timing",
        action="store_true",
        help="delay replies by their bytes' time at the baud + return delay",
    )
    emulate.add_argument(
        "--drop-id",
        type=int,
        action="append",
        default=[],
        metavar="ID",
        help="never send this id's replies (repeatable)",
    )
    emulate.add_argument(
        "--corrupt",
        type=float,
        default=0.0,
        metavar="P",
        help="corrupt each reply's CRC with probability P",
    )
    emulate.add_argument(
        "--overload",
        action="append",
        default=[],
        metavar="ID@T",
        help="overload servo ID at T seconds (repeatable)",
    )
    emulate.add_argument(
        "--unplug-at", type=float, default=None, metavar="T", help="close the pty at T seconds"
    )
    emulate.add_argument("--seconds", type=float, default=None, help="stop after X s")
    emulate.add_argument("--seed", type=int, default=0, help="seed of --corrupt (0)")

    bench = cmds.add_parser(
        "bus-bench",
        help="how fast the bus sustains one sync write + one sync read of every servo",
        description="Paced at --rate, each cycle writes every goal (one sync write) and "
        "reads every state (one sync read). Reports the rate achieved, the cycle time and "
        "the retried and failed transfers. --emulator runs against `hw emulate` in its "
        "own process.",
    )
    common(bench)
    bench.add_argument(
        "--emulator", action="store_true", help="start a virtual chain (wire timing off) and use it"
    )
    bench.add_argument("--wire-timing", action="store_true", help="with --emulator")
    bench.add_argument(
        "--rate", type=float, default=200.0, help="cycles per second (200; 0: back to back)"
    )
    bench.add_argument("--seconds", type=float, default=10.0, help="duration (10 s)")
    bench.add_argument("--json", action="store_true", help="print one JSON object")

    reboot = cmds.add_parser("reboot", help="reboot a servo to clear a shutdown")
    common(reboot)
    reboot.add_argument("--joint", required=True, help="joint name of the servo")


# --- buses ---------------------------------------------------------------------------


def _parse_faults(specs: list[str], rig: RigConfig) -> MockFaults:
    missing: set[int] = set()
    wrong_models: dict[int, str] = {}
    injected: dict[str, list[int]] = {"overload": [], "timeout": []}
    for spec in specs:
        kind, _, rest = spec.partition(":")
        try:
            if kind == "model":
                servo_id, _, name = rest.partition("=")
                wrong_models[int(servo_id)] = name
            elif kind in ("missing", "overload", "timeout"):
                servo_id = int(rest)
                if kind == "missing":
                    missing.add(servo_id)
                else:
                    injected[kind].append(servo_id)
            else:
                raise ValueError(kind)
        except ValueError as exc:
            raise ConfigError(
                f"--mock-fault {spec!r}: expected missing:ID, overload:ID, timeout:ID or "
                "model:ID=NAME"
            ) from exc
        ids = [int(rest.partition("=")[0])]
        if rig.joints and ids[0] not in rig.ids:
            raise ConfigError(f"--mock-fault {spec!r}: id {ids[0]} is not in {rig.path}")
    return MockFaults(
        missing_ids=frozenset(missing),
        wrong_models=wrong_models,
        overload_ids=tuple(injected["overload"]),
        timeout_ids=tuple(injected["timeout"]),
    )


def open_hw_bus(
    args: argparse.Namespace,
    rig: RigConfig,
    baud: int | None = None,
    emulator: EmulatorOptions | None = None,
) -> contextlib.AbstractContextManager[ServoBus]:
    """``open_bus`` for ``--mock``/``--mock-fault``/``--port``/``--baud`` (or ``emulator``)."""
    if args.mock_fault and not args.mock:
        raise ConfigError("--mock-fault needs --mock")
    return open_bus(
        rig,
        mock=args.mock,
        mock_faults=_parse_faults(args.mock_fault, rig) if args.mock else None,
        emulator=emulator,
        port=args.port,
        baud=baud or args.baud,
    )


def _rig(args: argparse.Namespace) -> RigConfig:
    return load_rig(args.rig or default_rig_path())


# --- commands ------------------------------------------------------------------------


def cmd_scan(args: argparse.Namespace) -> int:
    if args.mock:
        rig = load_rig(default_rig_path())
    else:
        rig = bare_rig(args.port or "/dev/ttyUSB0", args.baud or 1_000_000)
    bauds = sorted(BAUD_RATES.values()) if args.all_bauds else [args.baud or rig.baud]
    found = []
    for baud in bauds:
        with open_hw_bus(args, rig, baud) as bus:
            for info in bus.scan():
                found.append(
                    {
                        "id": info.servo_id,
                        "model": info.model_name,
                        "model_number": info.model_number,
                        "firmware": info.firmware,
                        "baud": baud,
                    }
                )
    if args.json:
        print(json.dumps({"servos": found}))
    else:
        for item in found:
            print(
                f"id {item['id']:3d}  {item['model']:<12s} firmware {item['firmware']:3d}  "
                f"{item['baud']} bit/s"
            )
        print(f"{len(found)} servo(s) found")
    return 0


def _check_row(check: ServoCheck) -> dict[str, Any]:
    """One servo of ``hw check --json``."""
    health = check.health
    return {
        "joint": check.joint,
        "id": check.servo_id,
        "model": check.model,
        "present": check.present,
        "voltage_v": health.voltage_v if health else None,
        "temperature_c": health.temperature_c if health else None,
        "hardware_error": health.hardware_error if health else None,
        "ok": check.ok,
        "problems": list(check.problems),
    }


def cmd_check(args: argparse.Namespace) -> int:
    rig = _rig(args)
    with open_hw_bus(args, rig) as bus:
        rows = [_check_row(check) for check in check_servos(bus)]
    ok = all(r["ok"] for r in rows)
    if args.json:
        print(json.dumps({"ok": ok, "rig": str(rig.path), "servos": rows}))
    else:
        for r in rows:
            state = "ok" if r["ok"] else "FAIL"
            detail = (
                f"{r['model']}, {r['voltage_v']:.1f} V, {r['temperature_c']:.0f} degC"
                if r["voltage_v"] is not None
                else ""
            )
            print(
                f"{state:4s}  id {r['id']:3d}  {r['joint']:<10s} {detail}"
                + ("" if r["ok"] else f"  <- {'; '.join(r['problems'])}")
            )
        bad = [r for r in rows if not r["ok"]]
        print(
            f"{len(rows) - len(bad)}/{len(rows)} servos ok"
            + (
                ""
                if ok
                else ": " + ", ".join(f"{describe(rig.joint(r['joint']), r['id'])}" for r in bad)
            )
        )
    return 0 if ok else 1


def cmd_calibrate(args: argparse.Namespace) -> int:
    rig = _rig(args)
    if args.out.exists() and not args.force:
        raise ConfigError(f"-o {args.out}: exists; pick another file or pass --force")
    with open_hw_bus(args, rig) as bus:
        try:
            bus.set_torque(False)
            if not args.yes:
                input(
                    "Torque is off. Put the rig in its neutral stance (all joints at 0: legs "
                    "straight out, feet on the ground), then press Enter... "
                )
            readings = read_zero_offsets(bus)
        finally:
            bus.set_torque(False)
    new = rig.with_zero_ticks({r.joint: r.new_ticks for r in readings})
    text = rig_to_toml(new)
    tmp = args.out.with_name(f".{args.out.name}.tmp")
    tmp.write_text(text)
    try:
        load_rig(tmp)  # the new offsets must keep every limit inside the servo's range
    except ConfigError as exc:
        tmp.unlink()
        raise ConfigError(f"calibration rejected: {exc}") from exc
    tmp.replace(args.out)
    print(f"{'joint':<10s} {'id':>3s} {'old zero':>9s} {'new zero':>9s} {'change':>9s}")
    for r in readings:
        change = math.degrees(r.change_rad)
        print(f"{r.joint:<10s} {r.servo_id:3d} {r.old_ticks:9d} {r.new_ticks:9d} {change:8.1f}°")
    print(f"wrote {args.out}")
    return 0


def cmd_set_id(args: argparse.Namespace) -> int:
    if not 0 <= args.to_id <= MAX_ID:
        raise ConfigError(f"--to {args.to_id}: Dynamixel ids are 0..{MAX_ID}")
    rig = (
        load_rig(default_rig_path())
        if args.mock
        else bare_rig(args.port or "/dev/ttyUSB0", args.baud or 1_000_000)
    )
    with open_hw_bus(args, rig) as bus:
        change_id(bus, args.from_id, args.to_id)
    print(f"servo id {args.from_id} is now id {args.to_id}")
    return 0


def cmd_configure(args: argparse.Namespace) -> int:
    rig = _rig(args)
    with open_hw_bus(args, rig) as bus:
        try:
            bus.configure()
        finally:
            bus.set_torque(False)
    g = rig.gains
    print(
        f"configured {len(rig.joints)} servos: return delay {rig.return_delay_us} us, position "
        f"mode, limits from {rig.path.name}, P/I/D {g.position_p}/{g.position_i}/"
        f"{g.position_d}, bus watchdog {rig.watchdog_ms} ms; torque is off"
    )
    return 0


def cmd_monitor(args: argparse.Namespace) -> int:
    rig = _rig(args)
    period = 1.0 / max(args.rate, 0.1)
    tty = sys.stdout.isatty()
    started = time.monotonic()
    health: dict[str, ServoHealth] = {}
    last_health = -1e9
    with open_hw_bus(args, rig) as bus:
        try:
            while args.seconds is None or time.monotonic() - started < args.seconds:
                state = bus.read_state()
                if time.monotonic() - last_health >= 1.0:
                    health = {h.joint: h for h in bus.read_health()}
                    last_health = time.monotonic()
                lines = [
                    f"{'joint':<10s} {'id':>3s} {'pos deg':>8s} {'vel deg/s':>9s} "
                    f"{'load %':>7s} {'V':>5s} {'degC':>5s}  errors"
                ]
                for joint in rig.joints:
                    h = health.get(joint.name)
                    lines.append(
                        f"{joint.name:<10s} {joint.servo_id:3d} "
                        f"{math.degrees(state.position[joint.name]):8.1f} "
                        f"{math.degrees(state.velocity[joint.name]):9.1f} "
                        f"{state.load[joint.name] * 100:7.1f} "
                        f"{h.voltage_v if h else float('nan'):5.1f} "
                        f"{h.temperature_c if h else float('nan'):5.0f}  "
                        f"{', '.join(h.errors) if h else ''}"
                    )
                lines.append(
                    f"retries {bus.stats.retries}, failed transfers "
                    f"{bus.stats.failures}  (Ctrl-C to stop)"
                )
                print(("\x1b[H\x1b[2J" if tty else "") + "\n".join(lines), flush=True)
                time.sleep(period)
        except KeyboardInterrupt:
            pass
    return 0


def cmd_torque_off(args: argparse.Namespace) -> int:
    rig = _rig(args)
    with open_hw_bus(args, rig) as bus:
        torque_off_verified(bus)
    print(f"torque off on all {len(rig.joints)} servos")
    return 0


def cmd_reboot(args: argparse.Namespace) -> int:
    rig = _rig(args)
    with open_hw_bus(args, rig) as bus:
        errors = reboot_servo(bus, args.joint)
    joint = rig.joint(args.joint)
    print(f"rebooted {describe(joint, joint.servo_id)}; hardware error status now 0x{errors:02x}")
    return 0


def cmd_emulate(args: argparse.Namespace) -> int:
    import signal

    from sim2real.emulator.server import Emulator, Faults

    rig = _rig(args)
    overload = {}
    for spec in args.overload:
        servo_id, _, at = spec.partition("@")
        try:
            overload[int(servo_id)] = float(at)
        except ValueError as exc:
            raise ConfigError(f"--overload {spec!r}: expected ID@SECONDS, e.g. 7@3.0") from exc
    if not 0.0 <= args.corrupt <= 1.0:
        raise ConfigError(f"--corrupt {args.corrupt}: a probability is in [0, 1]")
    faults = Faults(
        drop_ids=set(args.drop_id),
        corrupt_probability=args.corrupt,
        overload_at=overload,
        unplug_at=args.unplug_at,
        seed=args.seed,
    )
    servo = None
    if args.servo_params is not None:
        if not args.physics:
            raise ConfigError("--servo-params needs --physics (the servos then move MuJoCo)")
        from sim2real.sim.servo import load_servo_params

        servo = load_servo_params(args.servo_params)
    emulator = Emulator(
        rig,
        physics=args.physics,
        wire_timing=args.wire_timing,
        faults=faults,
        terrain=args.terrain,
        servo=servo,
    )

    def stop(signum: int, frame: object) -> None:
        emulator.request_stop()

    # handlers first: a SIGTERM right after the path is printed still gets the summary
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    if args.seconds is not None:
        signal.signal(signal.SIGALRM, stop)
        signal.setitimer(signal.ITIMER_REAL, args.seconds)
    print(emulator.path, flush=True)
    try:
        emulator.serve_forever()
    finally:
        emulator.close()
        print(json.dumps({**emulator.summary(), "unplugged": emulator.unplugged}), flush=True)
    return 0


def cmd_bus_bench(args: argparse.Namespace) -> int:
    from sim2real.hal.bus_bench import bus_limit_hz, measure_cycles

    rig = _rig(args)
    chain = EmulatorOptions(wire_timing=args.wire_timing) if args.emulator else None
    with open_hw_bus(args, rig, emulator=chain) as bus:
        report = measure_cycles(bus, rig, args.rate, args.seconds)
    target = "mock" if args.mock else args.port or rig.port
    report["target"] = "emulator" if args.emulator else target
    report["bus_limit_hz"] = bus_limit_hz(rig)
    if args.json:
        print(json.dumps(report))
    else:
        print(
            f"{report['cycles']} cycles in {report['seconds']:.2f} s: {report['rate_hz']:.1f} Hz "
            f"(asked {args.rate:g}); cycle mean {report['cycle_mean_ms']:.2f} ms, p99 "
            f"{report['cycle_p99_ms']:.2f} ms; retries {report['retries']}, failed "
            f"{report['failures']}, late cycles {report['late_cycles']}; the wire's limit at "
            f"{rig.baud} baud: {report['bus_limit_hz']:.0f} Hz"
        )
    return 0 if report["failures"] == 0 else 1


COMMANDS = {
    "bus-bench": cmd_bus_bench,
    "emulate": cmd_emulate,
    "scan": cmd_scan,
    "check": cmd_check,
    "calibrate": cmd_calibrate,
    "set-id": cmd_set_id,
    "configure": cmd_configure,
    "monitor": cmd_monitor,
    "torque-off": cmd_torque_off,
    "reboot": cmd_reboot,
}


def run_hw(args: argparse.Namespace) -> int:
    """Dispatch ``sim2real hw <command>``; errors propagate to ``cli.main``."""
    return COMMANDS[args.hw_command](args)
