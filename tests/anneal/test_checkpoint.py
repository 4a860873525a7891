"""Checkpoints: a run killed with SIGKILL and resumed ends bit-identical to one never stopped."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sim2real.cli import main

ARGS = [
    "--iterations",
    "150",
    "--episode-seconds",
    "1",
    "--save-every",
    "20",
    "--seed",
    "3",
    "--quiet",
]


def _iteration(checkpoint: Path) -> int:
    state = json.loads(checkpoint.read_text())["annealer"]
    return state["chains"][0]["iteration"] if "chains" in state else state["iteration"]


@pytest.mark.parametrize(
    "chains",
    [[], ["--chains", "4", "--scheme", "tempering", "--exchange-every", "7"]],
    ids=["one-chain", "4-chains-tempering"],
)
def test_sigkill_then_resume_is_bit_identical(tmp_path: Path, chains: list[str]) -> None:
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    args = [*ARGS, *chains]
    assert main(["anneal", "spider", "--out", str(whole), *args]) == 0
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim2real", "anneal", "spider", "--out", str(killed), *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    checkpoint = killed / "checkpoint.json"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if checkpoint.exists() and _iteration(checkpoint) >= 40:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)
    assert main(["anneal", "--resume", str(killed), "--quiet"]) == 0
    assert (whole / "anneal.csv").read_bytes() == (killed / "anneal.csv").read_bytes()
    a = json.loads((whole / "policy.json").read_text())
    b = json.loads((killed / "policy.json").read_text())
    assert a["params"] == b["params"]
    assert a["provenance"]["evaluations"] == b["provenance"]["evaluations"]


def test_resume_needs_a_checkpoint(tmp_path: Path, capsys) -> None:
    assert main(["anneal", "--resume", str(tmp_path)]) == 2
    assert "no checkpoint.json" in capsys.readouterr().err


def test_resume_and_a_character_conflict(tmp_path: Path, capsys) -> None:
    assert main(["anneal", "spider", "--resume", str(tmp_path)]) == 2
    assert main(["anneal"]) == 2
