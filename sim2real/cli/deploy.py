"""``sim2real export`` and ``sim2real deploy``: from a policy file to servos.

``deploy`` imports only the deploy runtime (numpy, onnxruntime, dynamixel_sdk,
pyserial); with ``--emulator`` the virtual chain (and, with ``--physics``, MuJoCo)
runs in a child process.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from sim2real.cli.options import SubParsers, add_json, add_rig, add_servo_params
from sim2real.errors import ConfigError

if TYPE_CHECKING:
    from sim2real.deploy.stop import StopRequest
    from sim2real.rig import RigConfig


def register(sub: SubParsers) -> None:
    """Add ``export`` and ``deploy`` to the CLI's subcommands."""
    export = sub.add_parser(
        "export",
        help="policy.json -> policy.onnx (checked against the numpy controller)",
        description="Export a policy file as an ONNX graph with its metadata. onnxruntime is "
        "checked against the numpy controller over 20 s of control steps; the file is written "
        "only if they agree to 1e-5 rad.",
    )
    export.add_argument("policy", type=Path, help="a policy.json")
    export.add_argument("-o", "--out", type=Path, required=True, help="the .onnx file to write")
    export.add_argument("--force", action="store_true", help="overwrite --out")
    export.set_defaults(run=run_export)

    deploy = sub.add_parser(
        "deploy",
        help="run an ONNX policy on the servos (or the virtual chain, or mock servos)",
        description="Check the rig, configure it, ramp to the policy's start pose, run the "
        "policy at its control rate with clamps, a step cap and NaN handling, then ramp to "
        "rest and turn torque off (read back). Ctrl-C, SIGTERM or SIGHUP ends the run the same "
        "way in any phase (exit status 130, 143 or 129 after the summary); a second one skips "
        "the ramp. A servo fault, a servo that resets, a supply or temperature outside the "
        "rig's [health] limits, a burst of timeouts or an unplug stops it at once (exit "
        "status 1).",
    )
    deploy.add_argument("--policy", type=Path, required=True, help="a policy .onnx")
    add_rig(deploy, "rig file (default: the bundled hardware/spider_rig.toml)")
    target = deploy.add_mutually_exclusive_group(required=True)
    target.add_argument("--port", help="serial device of the U2D2 (e.g. /dev/ttyUSB0)")
    target.add_argument(
        "--emulator",
        action="store_true",
        help="dry-run: start a virtual servo chain on a pty and use it",
    )
    target.add_argument("--mock", action="store_true", help="in-process mock servos")
    deploy.add_argument(
        "--physics",
        action="store_true",
        help="with --emulator: the servos move a MuJoCo simulation of the rig",
    )
    add_servo_params(
        deploy,
        "with --emulator --physics: the virtual servos differ from sim2real's servo "
        "model as this servo-parameter file says (plays a real rig for `sim2real sysid`)",
    )
    deploy.add_argument(
        "--seconds",
        type=float,
        default=None,
        help="run the policy this long (default: until Ctrl-C)",
    )
    deploy.add_argument("--log", type=Path, default=None, help="telemetry CSV, one row a cycle")
    deploy.add_argument(
        "--uncalibrated",
        action="store_true",
        help="with --port: run a rig file that `sim2real hw calibrate` did not write (no "
        "[calibration] table, as the bundled one): its zeros and directions are guesses",
    )
    deploy.add_argument(
        "--allow-slow-usb",
        action="store_true",
        help="with --port: run even if the USB adapter's latency timer is above 2 ms",
    )
    add_json(deploy, "print the summary as JSON")
    deploy.set_defaults(run=run_deploy)


def run_export(args: argparse.Namespace) -> int:
    """Run ``export``; exit status."""
    from sim2real.policy.onnx_export import export_policy
    from sim2real.policy.policy_file import load_policy
    from sim2real.sim.character import load_policy_character, policy_params

    policy = load_policy(args.policy)
    character = load_policy_character(policy, source=args.policy)
    policy_params(character, policy, args.policy)  # the right model?
    out, error = export_policy(args.policy, args.out, force=args.force)
    print(
        f"wrote {out} ({policy.controller_type}, {len(policy.joint_names)} joints, "
        f"{1 / policy.control_dt:g} Hz); onnxruntime vs numpy max error {error:.2g} rad"
    )
    return 0


def run_deploy(args: argparse.Namespace) -> int:
    """Run ``deploy``; exit status (1 when it stopped on a fault, 128 + the signal's number
    when a signal stopped it)."""
    from sim2real.deploy.stop import StopRequest

    # first of all, before the virtual chain starts: a signal from here on is a stop
    # request the loop honours in whatever phase it comes (deploy/stop.py)
    stop = StopRequest()
    restore = stop.install()
    try:
        return _deploy(args, stop)
    finally:
        restore()


def _deploy(args: argparse.Namespace, stop: StopRequest) -> int:
    from sim2real.connect import EmulatorOptions, open_bus
    from sim2real.deploy.loop import DeployLoop
    from sim2real.deploy.telemetry import TelemetryWriter
    from sim2real.hal.bus_bench import check_rate_fits_bus
    from sim2real.hal.usb_latency import LOW_LATENCY_MS, require_low_latency, slow_usb_advice
    from sim2real.policy.onnx_policy import OnnxPolicy
    from sim2real.rig import default_rig_path, load_rig

    if args.physics and not args.emulator:
        raise ConfigError("--physics needs --emulator")
    if args.servo_params is not None and not args.physics:
        raise ConfigError("--servo-params needs --emulator --physics")
    if args.servo_params is not None and not args.servo_params.is_file():
        raise ConfigError(f"--servo-params {args.servo_params}: no such file")
    if args.seconds is not None and not args.seconds > 0:
        raise ConfigError(f"--seconds {args.seconds}: must be > 0")
    rig = load_rig(args.rig or default_rig_path())
    if args.port:
        _require_calibrated(rig, args.uncalibrated)
    usb_ms = require_low_latency(args.port, args.allow_slow_usb) if args.port else None
    if usb_ms is not None and usb_ms > LOW_LATENCY_MS:
        print(f"sim2real deploy: warning: {slow_usb_advice(args.port, usb_ms)}", file=sys.stderr)
    policy = OnnxPolicy(args.policy)
    check_rate_fits_bus(rig, policy.control_dt, str(args.policy))
    telemetry = TelemetryWriter(args.log, policy.joint_names)
    chain = (
        EmulatorOptions(
            physics=args.physics,
            servo_params=args.servo_params,
            should_stop=lambda: stop.requested,
        )
        if args.emulator
        else None
    )
    with open_bus(rig, mock=args.mock, emulator=chain, port=args.port) as bus:
        loop = DeployLoop(bus, policy, rig, seconds=args.seconds, telemetry=telemetry, stop=stop)
        report = loop.run()
    if chain is not None and args.physics:
        keys = ("distance_m", "path_m", "lateral_m", "upright", "physics_lag_s", "servo_params")
        report.extra.update({k: chain.summary.get(k) for k in keys})
        # the hottest servo's thermal model at the end (max_temperature_c: the readings)
        report.extra["final_temperature_c"] = chain.summary.get("max_temperature_c")
    report.extra["usb_latency_timer_ms"] = usb_ms
    summary = report.summary()
    if args.json:
        print(json.dumps(summary))
    else:
        _print_summary(summary)
    if report.faults:
        for fault in report.faults:
            print(f"sim2real deploy: stopped on a fault: {fault['message']}", file=sys.stderr)
        return 1
    if stop.exit_status is not None:
        print(f"sim2real deploy: {summary['stop_reason']}", file=sys.stderr)
        return stop.exit_status
    return 0


def _require_calibrated(rig: RigConfig, uncalibrated: bool) -> None:
    """``deploy --port`` runs only a rig file that ``hw calibrate`` wrote, unless told."""
    if rig.calibration is None and not uncalibrated:
        raise ConfigError(
            f"{rig.path}: not calibrated (no [calibration] table), so its zeros and directions "
            f"are guesses. Run `sim2real hw calibrate --rig {rig.path} -o my_spider.toml` and "
            "deploy with `--rig my_spider.toml`, or pass --uncalibrated to run it anyway"
        )
    if rig.calibration is not None and not rig.calibration.directions_checked:
        print(
            f"sim2real deploy: warning: {rig.path} was calibrated with --yes: its joint "
            "directions were not checked",
            file=sys.stderr,
        )


def _print_summary(s: dict) -> None:
    print(
        f"{s['cycles']} cycles, {s['overruns']} overruns, {s['skipped_cycles']} skipped; "
        f"period mean {s['period_mean_ms'] or float('nan'):.2f} ms, p99 "
        f"{s['period_p99_ms'] or float('nan'):.2f} ms; retries {s['retries']}"
    )
    print(
        f"safety: {s['safety']}; stop: {s['stop_reason']}; torque off verified: "
        f"{s['torque_off_verified']}"
    )
    if s.get("watchdog_expiries"):
        when = ", ".join(f"{e['t_s']:.2f} s" for e in s["watchdog_events"])
        print(
            f"warning: the servos' bus watchdog expired {s['watchdog_expiries']} time(s) (at "
            f"{when}): the host stalled longer than the rig's watchdog_ms, the servos stopped "
            "until the loop re-armed them"
        )
    if "distance_m" in s:
        path = s.get("path_m")
        along = "" if path is None else f" ({path:.3f} m along its path)"
        hottest = s.get("final_temperature_c")
        heat = "" if hottest is None else f"; hottest servo {hottest:.1f} degC at the end"
        print(f"simulated rig walked {s['distance_m']:.3f} m{along}{heat}")
