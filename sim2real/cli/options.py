"""Option types and flags shared by several ``sim2real`` commands, defined once.

Argparse types raise ``ArgumentTypeError``, so a bad value exits 2 with the flag named.
"""

from __future__ import annotations

import argparse
import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path

SubParsers = argparse._SubParsersAction
"""What ``ArgumentParser.add_subparsers`` returns: where a command family adds its parsers."""

TERRAIN_HELP = "flat, rough, obstacles, slope or rolling"


def int_at_least(low: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from exc
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    return parse


positive_int = int_at_least(1)
non_negative_int = int_at_least(0)


def positive_float(text: str) -> float:
    """An argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def non_negative_float(text: str) -> float:
    """An argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


def default_candidates() -> int:
    """Candidates simulated at once by default: the CPUs, at most 4."""
    return max(1, min(os.cpu_count() or 1, 4))


def flag_given(argv: list[str], flag: str) -> bool:
    """Whether the command line ``argv`` sets ``flag`` (``--flag V`` or ``--flag=V``), as
    opposed to the parser's default standing in for it."""
    return any(a == flag or a.startswith(flag + "=") for a in argv)


def flags_given(argv: list[str], flags: tuple[str, ...]) -> list[str]:
    """Those of ``flags`` the command line ``argv`` sets (``flag_given``), in order."""
    return [flag for flag in flags if flag_given(argv, flag)]


def add_json(parser: argparse.ArgumentParser, what: str = "print one JSON object") -> None:
    """``--json``: machine-readable output."""
    parser.add_argument("--json", action="store_true", help=what)


def add_threads(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--threads N``: MuJoCo worker threads (0: all CPUs)."""
    parser.add_argument(
        "--threads",
        type=non_negative_int,
        default=0,
        help="MuJoCo worker threads (default 0: all CPUs)",
    )


def add_servo_params(parser: argparse.ArgumentParser, what: str) -> None:
    """``--servo-params FILE``: a servo-parameter file (TOML ``[servo]``); ``what`` says its use."""
    parser.add_argument("--servo-params", type=Path, default=None, metavar="FILE", help=what)


def add_rig(parser: argparse.ArgumentParser, what: str) -> None:
    """``--rig FILE``: a rig file; ``what`` says its default."""
    parser.add_argument("--rig", type=Path, default=None, help=what)


@contextlib.contextmanager
def no_empty_out_left(out: Path | None) -> Iterator[None]:
    """On an error or Ctrl-C, remove ``out`` (and parents) if this command created them and
    they are still empty: a failed command leaves no empty ``--out`` behind."""
    created: list[Path] = []
    if out is not None:
        folder = Path(out).absolute()
        while not folder.exists() and folder != folder.parent:
            created.append(folder)
            folder = folder.parent
    try:
        yield
    except BaseException:
        for folder in created:  # deepest first
            try:
                folder.rmdir()  # only an empty directory goes
            except OSError:
                break
        raise
