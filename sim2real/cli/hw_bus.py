"""The bus every ``sim2real hw`` command opens: its flags, ``--mock-fault`` specs, the rig file."""

from __future__ import annotations

import argparse
import contextlib

from sim2real.cli.options import add_rig
from sim2real.connect import EmulatorOptions, open_bus
from sim2real.errors import ConfigError
from sim2real.hal.mock import MockFaults
from sim2real.hal.types import ServoBus
from sim2real.rig import RigConfig, default_rig_path, load_rig

RIG_HELP = "rig file (default: the bundled hardware/spider_rig.toml)"
FAULT_HELP = (
    "with --mock: inject a fault, KIND:ID with KIND missing, overload, timeout, or "
    "model:ID=NAME (repeatable)"
)


def add_bus_flags(parser: argparse.ArgumentParser, rig: bool = True) -> None:
    """``--rig`` (unless ``rig`` is False), ``--port``, ``--baud``, ``--mock``, ``--mock-fault``."""
    if rig:
        add_rig(parser, RIG_HELP)
    parser.add_argument("--port", default=None, help="serial device (default: the rig's)")
    parser.add_argument(
        "--baud", type=int, default=None, help="bit/s (default: the rig's, 1000000)"
    )
    parser.add_argument("--mock", action="store_true", help="simulated servos, no hardware")
    parser.add_argument(
        "--mock-fault", action="append", default=[], metavar="KIND:ID", help=FAULT_HELP
    )


def parse_mock_faults(specs: list[str], rig: RigConfig) -> MockFaults:
    """Parse ``--mock-fault`` specs: missing:ID, overload:ID, timeout:ID, model:ID=NAME."""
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
        fault_id = int(rest.partition("=")[0])
        if rig.joints and fault_id not in rig.ids:
            raise ConfigError(f"--mock-fault {spec!r}: id {fault_id} is not in {rig.path}")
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
        mock_faults=parse_mock_faults(args.mock_fault, rig) if args.mock else None,
        emulator=emulator,
        port=args.port,
        baud=baud or args.baud,
    )


def rig_from_args(args: argparse.Namespace) -> RigConfig:
    """The rig file ``--rig`` names, or the bundled one."""
    return load_rig(args.rig or default_rig_path())
