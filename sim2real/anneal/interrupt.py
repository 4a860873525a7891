"""Stop requests of an annealing run: Ctrl-C, SIGTERM, SIGHUP as a flag, never an exception.

``install_stop(stop, out)`` makes the first of those signals only count
(``StopRequest.request``, deploy/stop.py): the run (anneal/run.py) asks between
iterations, finishes the one in flight, saves policy.json and checkpoint.json and ends;
nothing is raised into whatever code happened to run (a KeyboardInterrupt raised inside
a finalizer is lost: "Exception ignored in ..."). A second signal exits at once with
128 + its number: the files of the last checkpoint are whole (they are written to a
temporary file and renamed), so ``sim2real anneal --resume DIR`` goes on from there.

Inside ``Interruptible(stop)`` (the observers' turn, when the run's state is whole and
logged: a live clip being rendered, the final plot) a request also raises
KeyboardInterrupt, which ``Interruptible`` swallows: the run need not wait for a render
it will not use, and nothing of the run is lost by cutting it.
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable
from pathlib import Path

from sim2real.deploy.stop import STOP_SIGNALS, StopRequest, nohup

__all__ = ["STOP_SIGNALS", "Interruptible", "StopRequest", "install_stop"]

#: StopRequest.phase while a request may cut the code running short (Interruptible)
INTERRUPTIBLE = "interruptible"


def install_stop(
    stop: StopRequest, out: Path, plan: str = "stopping after this iteration and saving"
) -> Callable[[], None]:
    """Handle STOP_SIGNALS with ``stop``; returns what restores the old handlers.

    ``plan`` is what the first signal's line says the run does next, before ``out``.
    Off the main thread (where Python cannot set handlers) nothing is installed. A
    hangup the process was told to ignore stays ignored: ``nohup sim2real anneal ...``
    goes on when its terminal hangs up. (SIGINT and SIGTERM always count: a shell starts
    background jobs with SIGINT ignored, and ``kill -INT`` must still stop them well.)
    """
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def handler(signum: int, frame: object) -> None:
        stop.request(signum)
        name = signal.Signals(signum).name
        if stop.urgent:
            _say(f"{name} again: exiting now; the last checkpoint in {out} is whole")
            os._exit(128 + signum)
        _say(f"{name}: {plan} {out} (again: exit at once)")
        if stop.phase == INTERRUPTIBLE:
            raise KeyboardInterrupt  # Interruptible catches it

    previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS if not nohup(s)}

    def restore() -> None:
        for sig, old in previous.items():
            signal.signal(sig, old)

    return restore


def _say(line: str) -> None:
    """One line on stderr, unbuffered: a handler may interrupt a write to sys.stderr."""
    os.write(2, f"\n{line}\n".encode())


class Interruptible:
    """``with Interruptible(stop):`` code a stop request may cut short (see the module).

    Returns from the block, swallowing the KeyboardInterrupt, when ``stop`` was requested;
    with ``stop`` None it changes nothing.
    """

    def __init__(self, stop: StopRequest | None) -> None:
        self.stop = stop
        self._previous = ""

    def __enter__(self) -> Interruptible:
        if self.stop is not None:
            self._previous, self.stop.phase = self.stop.phase, INTERRUPTIBLE
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: object, tb: object) -> bool:
        if self.stop is None:
            return False
        self.stop.phase = self._previous
        return kind is KeyboardInterrupt and self.stop.requested
