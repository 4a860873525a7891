"""Stop requests by signal: Ctrl-C (SIGINT), SIGTERM and SIGHUP, in every phase of a run.

``StopRequest.install`` replaces the handlers of those signals with one that only counts:
it never raises, so a transfer on the bus is never cut in half. The deploy loop asks
``requested`` between servo writes and ramp steps and before each control cycle. The
first request ends the run the safe way (no new phase starts; with torque on, a ramp to
the rest pose, then torque off, read back); the second (``urgent``) skips whatever
ramp is left: torque off at once. ``sim2real deploy`` installs it before it starts
the virtual chain, so a signal during start-up is honoured too, and exits with
``exit_status`` (128 + the signal's number: 130 for SIGINT, 143 for SIGTERM, 129 for
SIGHUP) after printing its summary.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable

#: the signals that request a stop: Ctrl-C, `kill`, an SSH session dropping
STOP_SIGNALS = tuple(
    s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None
)


def nohup(signum: int) -> bool:
    """Whether ``signum`` is a hangup the process was started ignoring (``nohup``)."""
    hangup = getattr(signal, "SIGHUP", None)
    return signum == hangup and signal.getsignal(signum) is signal.SIG_IGN


class StopRequest:
    """Counts stop requests; remembers the first one's signal and the phase it came in.

    Attributes:
        phase: what the run is doing now (the loop sets it: "pre-flight", "configure",
            "torque on", "ramp up", "policy", "ramp down"); "start-up" before.
        count: how many requests have come.
        signum: the first request's signal number (None: none yet).
        phase_at_request: ``phase`` when the first request came.
    """

    def __init__(self) -> None:
        self.phase = "start-up"
        self.count = 0
        self.signum: int | None = None
        self.phase_at_request: str | None = None

    def request(self, signum: int = signal.SIGINT) -> None:
        """A stop request (what the handler calls; tests call it directly)."""
        self.count += 1
        if self.signum is None:
            self.signum = signum
            self.phase_at_request = self.phase

    @property
    def requested(self) -> bool:
        return self.count > 0

    @property
    def urgent(self) -> bool:
        """A second request came: skip the ramp down, torque off at once."""
        return self.count > 1

    @property
    def signal_name(self) -> str | None:
        return None if self.signum is None else signal.Signals(self.signum).name

    @property
    def exit_status(self) -> int | None:
        """128 + the first request's signal number, the shell's convention (None: none)."""
        return None if self.signum is None else 128 + int(self.signum)

    def install(self) -> Callable[[], None]:
        """Handle STOP_SIGNALS with ``request``; returns what restores the old handlers.

        Off the main thread (where Python cannot set handlers) nothing is installed.
        """
        if threading.current_thread() is not threading.main_thread():
            return lambda: None

        def handler(signum: int, frame: object) -> None:
            self.request(signum)

        previous = {s: signal.signal(s, handler) for s in STOP_SIGNALS}

        def restore() -> None:
            for sig, old in previous.items():
                signal.signal(sig, old)

        return restore
