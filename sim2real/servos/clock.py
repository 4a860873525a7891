"""Where time comes from, for whatever runs servos on a clock (mock servos, the virtual chain).

A clock is called for the present time [s] (monotonic; its zero means nothing).
``MonotonicClock`` is the real one. ``ManualClock`` moves only when told to
(``advance``, ``set``), so a test steps time instead of sleeping and then
asserting. A thread that waits for input or for the next thing due on the clock
asks the clock how long to block (``real_wait``): the real clock says "until it
is due"; a manual clock, whose time does not pass by itself, says "look again
in a millisecond" (its owner steps it meanwhile).

Any callable returning seconds (``time.monotonic``, a ``ManualClock``) serves
where only the present time is needed.
"""

from __future__ import annotations

import time
from typing import Protocol

#: how long a thread on a manual clock blocks before it looks at the clock again [s, real]
MANUAL_POLL_S = 0.001


class Clock(Protocol):
    """The present time, and how long to block for something due later."""

    def __call__(self) -> float:
        """The present time [s]."""
        ...

    def real_wait(self, seconds: float) -> float:
        """Real seconds to block for an event ``seconds`` of this clock's time from now."""
        ...


class MonotonicClock:
    """The real clock: ``time.monotonic`` [s]."""

    __call__ = staticmethod(time.monotonic)  # called as often as the loop turns: no wrapper

    def real_wait(self, seconds: float) -> float:
        return max(0.0, seconds)


class ManualClock:
    """A clock that moves only when told to [s].

    Args:
        start: its time at first [s].
    """

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)

    def __call__(self) -> float:
        return self._now

    def advance(self, seconds: float) -> None:
        """Move on by ``seconds`` [s] (not backwards: the clock is monotonic)."""
        if seconds < 0:
            raise ValueError(f"a monotonic clock cannot go back ({seconds} s)")
        self._now += seconds

    def set(self, now: float) -> None:
        """Move on to time ``now`` [s] (not earlier than the present)."""
        if now < self._now:
            raise ValueError(f"a monotonic clock cannot go back (from {self._now} s to {now} s)")
        self._now = float(now)

    def real_wait(self, seconds: float) -> float:
        # its time passes only when the owner steps it: block briefly, then look again
        return 0.0 if seconds <= 0 else MANUAL_POLL_S
