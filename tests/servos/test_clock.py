"""Clocks: the real one runs by itself, a manual one only when told to."""

from __future__ import annotations

import pytest

from sim2real.servos.clock import MANUAL_POLL_S, ManualClock, MonotonicClock


def test_a_manual_clock_moves_only_when_told_to() -> None:
    clock = ManualClock(start=2.0)
    assert clock() == clock() == 2.0
    clock.advance(0.25)
    assert clock() == 2.25
    clock.set(3.0)
    assert clock() == 3.0
    with pytest.raises(ValueError, match="cannot go back"):
        clock.advance(-0.1)
    with pytest.raises(ValueError, match="cannot go back"):
        clock.set(2.5)
    assert clock() == 3.0


def test_how_long_a_waiting_thread_blocks() -> None:
    # the real clock: until the event is due; a manual one: briefly, then look again
    assert MonotonicClock().real_wait(0.0004) == 0.0004
    assert MonotonicClock().real_wait(-1.0) == 0.0
    assert ManualClock().real_wait(0.0004) == MANUAL_POLL_S
    assert ManualClock().real_wait(0.0) == 0.0


def test_the_real_clock_is_monotonic() -> None:
    clock = MonotonicClock()
    assert clock() <= clock()
