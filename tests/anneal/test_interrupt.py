"""Runs survive their end: a stop request saves the run, and --resume ends it bit-identical."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim2real.anneal.interrupt import Interruptible, StopRequest, install_stop
from sim2real.anneal.observers import RunContext, RunObserver
from sim2real.anneal.run import resume_anneal, run_anneal
from sim2real.anneal.settings import AnnealSettings
from sim2real.cli import main
from sim2real.optim import LogRow

RUN = ["--episode-seconds", "1", "--seed", "4", "--quiet"]


def _rows(csv: Path) -> int:
    return max(0, csv.read_text().count("\n") - 1) if csv.is_file() else 0


def _start(out: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "sim2real", "anneal", "spider", "--out", str(out), *RUN, *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for(proc: subprocess.Popen, ready, what: str) -> None:
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline and not ready():
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before {what}"
    assert ready(), f"no {what} within 120 s"


@pytest.mark.parametrize(
    ("sig", "status", "chains", "threads"),
    [(signal.SIGINT, 130, [], ["--threads", "2"]), (signal.SIGTERM, 143, ["--chains", "4"], [])],
    ids=["sigint-resumed-on-2-threads", "sigterm-4-chains"],
)
def test_a_signal_saves_the_run_and_resume_ends_it_bit_identical(
    tmp_path: Path, sig: int, status: int, chains: list[str], threads: list[str]
) -> None:
    stopped, whole = tmp_path / "stopped", tmp_path / "whole"
    args = ["--iterations", "200", *chains]  # the first save would be at 500
    proc = _start(stopped, *args, *(["--threads", "1"] if threads else []))
    _wait_for(proc, lambda: _rows(stopped / "anneal.csv") >= 1, "its first iteration")
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == status, err
    assert "Traceback" not in err
    assert f"sim2real anneal --resume {stopped}" in out
    assert (stopped / "policy.json").is_file() and (stopped / "checkpoint.json").is_file()
    done = json.loads((stopped / "policy.json").read_text())["provenance"]["iterations_done"]
    assert done < 200
    if threads:  # the checkpoint holds the run's own thread count
        saved = json.loads((stopped / "checkpoint.json").read_text())
        assert saved["settings"]["threads"] == 1
    assert main(["anneal", "--resume", str(stopped), "--quiet", *threads]) == 0
    if threads:  # and went on with the thread count the resume gave
        saved = json.loads((stopped / "checkpoint.json").read_text())
        assert saved["settings"]["threads"] == 2
    assert main(["anneal", "spider", "--out", str(whole), *RUN, *args]) == 0
    assert (stopped / "anneal.csv").read_bytes() == (whole / "anneal.csv").read_bytes()
    a = json.loads((stopped / "policy.json").read_text())
    b = json.loads((whole / "policy.json").read_text())
    assert a["params"] == b["params"]


def test_a_second_signal_exits_at_once_and_keeps_the_checkpoint(tmp_path: Path) -> None:
    out = tmp_path / "run"
    proc = _start(out, "--iterations", "400", "--save-every", "5")
    _wait_for(proc, lambda: (out / "checkpoint.json").is_file(), "its first checkpoint")
    proc.send_signal(signal.SIGINT)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    json.loads((out / "checkpoint.json").read_text())  # whole, not half-written
    assert main(["anneal", "--resume", str(out), "--quiet"]) == 0
    assert _rows(out / "anneal.csv") == 401  # iterations 0 to 400


class StopAt(RunObserver):
    """Requests a stop once iteration ``at`` is done; writes down what it was told."""

    def __init__(self, stop: StopRequest, at: int) -> None:
        self.stop, self.at = stop, at
        self.ended = self.closed = False

    def on_iteration(self, run: RunContext, rows: list[LogRow]) -> None:
        if rows[-1].iteration >= self.at:
            self.stop.request(signal.SIGTERM)

    def on_end(self, run: RunContext) -> None:
        self.ended = True

    def close(self) -> None:
        self.closed = True


def _settings(out: Path, **kwargs) -> AnnealSettings:
    out.mkdir()
    kwargs = {"iterations": 12, **kwargs}
    return AnnealSettings(character="spider", out=out, seed=5, episode_seconds=0.2, **kwargs)


@pytest.mark.parametrize("chains", [1, 3], ids=["one-chain", "3-chains"])
def test_a_stopped_run_skips_on_end_closes_its_observers_and_resumes(
    tmp_path: Path, chains: int
) -> None:
    stop = StopRequest()
    observer = StopAt(stop, 4)
    summary = run_anneal(
        _settings(tmp_path / "a", chains=chains), False, observers=[observer], stop=stop
    )
    assert summary.stopped_by == "SIGTERM"
    assert (observer.ended, observer.closed) == (False, True)
    assert 4 <= summary.result.iterations < 12
    resumed = resume_anneal(tmp_path / "a", False)
    whole = run_anneal(_settings(tmp_path / "b", chains=chains), False)
    assert resumed.stopped_by is None
    assert (tmp_path / "a/anneal.csv").read_bytes() == (tmp_path / "b/anneal.csv").read_bytes()
    assert resumed.result.xbest.tolist() == whole.result.xbest.tolist()


class SteppedClock:
    """A monotonic clock [s] that moves only when told."""

    def __init__(self) -> None:
        self.now = 1000.0

    def __call__(self) -> float:
        return self.now


class Watch(RunObserver):
    """Moves the clock 61 s after iterations 2 and 6; notes the checkpoint each time."""

    def __init__(self, clock: SteppedClock) -> None:
        self.clock = clock
        self.saved: list[int | None] = []

    def on_iteration(self, run: RunContext, rows: list[LogRow]) -> None:
        checkpoint = run.out / "checkpoint.json"
        state = json.loads(checkpoint.read_text())["annealer"] if checkpoint.is_file() else None
        self.saved.append(None if state is None else state["iteration"])
        if rows[-1].iteration in (2, 6):
            self.clock.now += 61.0


def test_checkpoints_come_every_save_every_seconds_of_the_clock(tmp_path: Path) -> None:
    clock = SteppedClock()
    watch = Watch(clock)
    settings = _settings(tmp_path / "run", candidates=1, save_every=10**6, iterations=10)
    run_anneal(settings, False, observers=[watch], clock=clock)
    # iterations 0..10, one row each (candidates=1); a save once 60 s passed, at the next one
    assert watch.saved == [None] * 3 + [3] * 4 + [7] * 4


class SlowEnd(RunObserver):
    """Signals its own process during on_end, then 'renders' for up to 10 s."""

    def __init__(self) -> None:
        self.rendered = self.closed = False

    def on_end(self, run: RunContext) -> None:
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):
            time.sleep(0.01)
        self.rendered = True

    def close(self) -> None:
        self.closed = True


def test_a_signal_cuts_a_slow_on_end_short_with_the_files_written(tmp_path: Path) -> None:
    stop, slow, after = StopRequest(), SlowEnd(), StopAt(StopRequest(), 10**6)
    restore = install_stop(stop, tmp_path / "run")
    try:
        summary = run_anneal(_settings(tmp_path / "run"), False, observers=[slow, after], stop=stop)
    finally:
        restore()
    assert summary.stopped_by == "SIGINT"
    assert summary.result.iterations == 12  # the run was over: only the wrap-up was cut
    assert (slow.rendered, slow.closed, after.ended, after.closed) == (False, True, False, True)
    assert (tmp_path / "run/policy.json").is_file()


def test_a_signal_the_process_ignores_stays_ignored(tmp_path: Path) -> None:
    """``nohup sim2real anneal``: SIGHUP was ignored before the run, and stays so; a
    SIGINT ignored (as a shell starts background jobs) still stops it."""
    outer = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGHUP, signal.SIGINT)}
    try:
        stop = StopRequest()
        restore = install_stop(stop, tmp_path / "run")
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        os.kill(os.getpid(), signal.SIGHUP)
        assert not stop.requested
        os.kill(os.getpid(), signal.SIGINT)
        assert stop.requested and stop.signal_name == "SIGINT"
        restore()
        assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        for sig, handler in outer.items():
            signal.signal(sig, handler)


def test_interruptible_lets_other_interrupts_through() -> None:
    with pytest.raises(KeyboardInterrupt), Interruptible(StopRequest()):
        raise KeyboardInterrupt  # no stop was requested: not ours to swallow
    with pytest.raises(KeyboardInterrupt), Interruptible(None):
        raise KeyboardInterrupt
