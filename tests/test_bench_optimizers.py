"""sim2real bench optimizers: every optimizer at one budget, the JSON shape --json promises,
honest episode counts, the plot, and a stop by signal (no fitness asserted)."""

from __future__ import annotations

import json
import select
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from sim2real.bench_optimizers import OPTIMIZERS, RunTrace, bench_optimizers
from sim2real.cli import main

pytest.importorskip("cma")

LONG = ["--episodes", "100000", "--episode-seconds", "0.2", "--optimizers", "cma"]
TINY = ["--episodes", "40", "--episode-seconds", "0.2", "--seeds", "1"]


def test_json_has_every_optimizer_at_the_budget(tmp_path: Path, capsys) -> None:
    assert main(["bench", "optimizers", *TINY, "--json", "--out", str(tmp_path)]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report) == {"results", "reference"}
    assert list(report["results"]) == list(OPTIMIZERS) and "cma" in report["results"]
    reference = report["reference"]
    cma_means = {n: r["mean"] for n, r in report["results"].items() if n.startswith("cma")}
    assert reference["fitness"] == max(cma_means.values()) == cma_means[reference["optimizer"]]
    for name, figures in report["results"].items():
        assert set(figures) == {"best", "mean", "episodes", "seconds", "to_reference"}, name
        reached = figures["to_reference"]
        assert (reached["episodes"][0] is None) == (figures["best"][0] < reference["fitness"])
        assert len(figures["best"]) == len(figures["episodes"]) == len(figures["seconds"]) == 1
        assert figures["mean"] == pytest.approx(figures["best"][0])
        assert 0 < figures["episodes"][0] <= 40
    assert report["results"]["anneal"]["episodes"] == [40]  # the schedule ends at the budget
    assert report["results"]["chains8"]["episodes"] == [40]  # 8 starts + 4 iterations of 8
    assert report["results"]["cma"]["episodes"] == [1 + 2 * 16]  # the start + 2 generations
    assert (tmp_path / "optimizers.png").stat().st_size > 0
    traces = json.loads((tmp_path / "optimizers.json").read_text())["traces"]
    assert traces["cma"][0]["episodes"] == [1, 17, 33]


def test_the_table_says_how_many_seeds_reached_the_strongest_cma(capsys) -> None:
    args = ["--episodes", "40", "--episode-seconds", "0.2", "--seeds", "1", "2"]
    assert main(["bench", "optimizers", *args, "--optimizers", "cma", "anneal"]) == 0
    out = capsys.readouterr().out
    cma_row = next(line for line in out.splitlines() if line.startswith("cma "))
    assert " 1/2 " in cma_row or " 2/2 " in cma_row  # a seed at or above the mean: >= 1
    assert "reached cma's mean best" in out


def test_a_run_reaches_a_fitness_at_its_first_batch_at_or_above_it() -> None:
    trace = RunTrace(episodes=[1, 5, 9], best=[0.1, 0.4, 0.7], seconds_at=[0.5, 2.0, 3.5])
    assert trace.reached(0.4) == (5, 2.0)
    assert trace.reached(0.05) == (1, 0.5)
    assert trace.reached(0.71) is None


def test_a_stop_request_reports_the_runs_so_far() -> None:
    looks = iter(range(10**6))
    report, _ = bench_optimizers(
        "spider", 40, 0.2, (1, 2), names=["anneal", "cma"], should_stop=lambda: next(looks) > 3
    )
    assert list(report["results"]) == ["anneal"]
    assert report["results"]["anneal"]["episodes"][0] < 40  # the run in flight, cut short


def test_unknown_optimizer_is_a_usage_error(capsys) -> None:
    assert main(["bench", "optimizers", *TINY, "--optimizers", "gradient-descent"]) == 2
    assert "valid: anneal" in capsys.readouterr().err


def test_sigint_stops_after_the_batch_in_flight_with_130() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim2real", "bench", "optimizers", "--json", "--seeds", "1", *LONG],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        # its first line says the first run is under way (the handler is in place by then)
        ready, _, _ = select.select([proc.stderr], [], [], 120)
        assert ready and "cma seed 1: running" in proc.stderr.readline()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "stopped by SIGINT" in err
    assert 0 < json.loads(out)["results"]["cma"]["episodes"][0] < 100000
