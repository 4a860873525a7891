"""The ``sim2real`` command line: one parser, every command family registered the same way.

Each family module has ``register(sub)``, which adds its parsers and sets ``run`` (a function
``(args) -> exit status``) as their default; ``main`` parses, calls ``args.run(args)`` and maps
errors to exit statuses: 0 success, 1 unexpected failure, 2 usage or configuration error (bad
flags, unknown names, malformed files, a policy for another model), 130 on Ctrl-C.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator, Sequence

from sim2real import __version__
from sim2real.cli import (
    adapt,
    anneal,
    bench,
    demo,
    deploy,
    evaluate,
    hw,
    importers,
    play,
    ppo,
    sysid,
    wrap_onnx,
)
from sim2real.cli.options import SubParsers, no_empty_out_left
from sim2real.deploy.stop import nohup
from sim2real.errors import ConfigError, PolicyMismatchError, Sim2RealError

EXIT_USAGE = 2


REGISTRARS: tuple[Callable[[SubParsers], None], ...] = (
    anneal.register,
    evaluate.register,
    demo.register,
    bench.register,
    play.register,
    anneal.register_plot,
    evaluate.register_characters,
    deploy.register,
    wrap_onnx.register,
    hw.register,
    importers.register,
    sysid.register,
    adapt.register,
    ppo.register,
)
"""Every command family, in the order ``sim2real --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The ``sim2real`` parser with every command registered."""
    parser = argparse.ArgumentParser(
        prog="sim2real",
        description="Anneal PD-target locomotion controllers in MuJoCo (the spider of Poyart "
        "2010 and friends), evaluate them, and carry them onto Dynamixel servos.",
    )
    parser.add_argument("--version", action="version", version=f"sim2real {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for register in REGISTRARS:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default: sys.argv[1:]); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    args.argv = argv
    try:
        with no_empty_out_left(getattr(args, "out", None)), _terminate_as_interrupt():
            return args.run(args)
    except (ConfigError, PolicyMismatchError) as exc:
        print(f"sim2real {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except Sim2RealError as exc:
        print(f"sim2real {args.command}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    except Terminated as exc:
        name = signal.Signals(exc.signum).name
        print(f"sim2real {args.command}: stopped by {name}", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print(f"sim2real {args.command}: interrupted", file=sys.stderr)
        return 130


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP during a command that handles no signals itself (sysid, bench,
    import-x3d, ...): unwound like a Ctrl-C, so ``finally`` blocks run (atomic writes
    clean up, emulator children stop), and the exit status is 128 + the signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _terminate_as_interrupt() -> Iterator[None]:
    """SIGTERM and SIGHUP raise ``Terminated`` while a command runs (anneal and deploy
    install their own handlers inside, which take precedence until they restore these);
    a hangup the process was told to ignore (``nohup``) stays ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def raise_terminated(signum: int, frame: object) -> None:
        raise Terminated(signum)

    previous = {
        s: signal.signal(s, raise_terminated)
        for s in (signal.SIGTERM, signal.SIGHUP)
        if not nohup(s)
    }
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def entry_point() -> None:
    """Console-script entry: ``sys.exit(main())``."""
    try:
        sys.exit(main())
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        sys.exit(0)
