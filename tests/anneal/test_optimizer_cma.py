"""``anneal --optimizer cma``: a run writes its policy with the optimizer in the provenance,
stops and resumes exactly, and refuses the annealer's flags."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sim2real.anneal.interrupt import StopRequest
from sim2real.anneal.observers import RunObserver
from sim2real.anneal.run import resume_anneal, run_anneal
from sim2real.anneal.settings import AnnealSettings
from sim2real.cli import main

pytest.importorskip("cma")

RUN = ["--episode-seconds", "0.3", "--seed", "2", "--quiet", "--optimizer", "cma"]


def test_a_cma_run_writes_a_policy_that_records_the_optimizer(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["anneal", "spider", "--out", str(out), *RUN, "--iterations", "3"]) == 0
    assert "after 3 iterations, 49 candidates" in capsys.readouterr().out
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    assert provenance["optimizer"] == "cma" and "schedule" not in provenance
    assert provenance["cma"]["popsize"] == 16 and provenance["cma"]["sigma0"] == 0.25
    assert provenance["cma"]["generations"] == 3 and provenance["evaluations"] == 49
    rows = (out / "anneal.csv").read_text().splitlines()
    assert len(rows) == 1 + 4  # the header, the start, three generations
    checkpoint = json.loads((out / "checkpoint.json").read_text())
    assert checkpoint["settings"]["optimizer"] == "cma"
    assert len(checkpoint["annealer"]["generations"]) == 3


def test_the_default_run_records_the_annealer(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["--episode-seconds", "0.2", "--iterations", "2", "--quiet"]
    assert main(["anneal", "spider", "--out", str(out), *args]) == 0
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    assert provenance["optimizer"] == "anneal" and provenance["schedule"]["rate"] == 0.9998


class _StopAt(RunObserver):
    """Requests a stop once the run has done ``iteration`` iterations, like a Ctrl-C."""

    def __init__(self, stop: StopRequest, iteration: int) -> None:
        self.stop, self.iteration = stop, iteration

    def on_iteration(self, run, rows) -> None:
        if rows[-1].iteration >= self.iteration:
            self.stop.request()


def test_a_stopped_cma_run_resumes_to_the_same_end(tmp_path: Path) -> None:
    def settings(out: Path) -> AnnealSettings:
        out.mkdir()
        return AnnealSettings(
            character="spider",
            out=out,
            seed=2,
            iterations=5,
            episode_seconds=0.3,
            optimizer="cma",
            popsize=6,
        )

    whole = run_anneal(settings(tmp_path / "whole"), progress=False)
    stop = StopRequest()
    cut = settings(tmp_path / "cut")
    stopped = run_anneal(cut, progress=False, observers=[_StopAt(stop, 2)], stop=stop)
    assert stopped.result.iterations == 2 and stopped.stopped_by == "SIGINT"
    resumed = resume_anneal(tmp_path / "cut", progress=False)
    assert resumed.result.fbest == whole.result.fbest
    assert (tmp_path / "cut" / "anneal.csv").read_bytes() == (
        tmp_path / "whole" / "anneal.csv"
    ).read_bytes()
    a = json.loads((tmp_path / "cut" / "policy.json").read_text())
    b = json.loads((tmp_path / "whole" / "policy.json").read_text())
    assert a["params"] == b["params"]


def test_cma_refuses_the_annealers_flags(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert (
        main(["anneal", "spider", "--out", str(out), *RUN, "--chains", "4", "--rate", "0.9"]) == 2
    )
    assert "--chains, --rate belong to the annealer" in capsys.readouterr().err
    assert not out.exists()


def test_sigma0_sets_the_first_step_and_belongs_to_cma(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    args = ["anneal", "spider", "--out", str(out), *RUN, "--iterations", "2", "--sigma0", "0.05"]
    assert main(args) == 0
    provenance = json.loads((out / "policy.json").read_text())["provenance"]
    assert provenance["cma"]["sigma0"] == 0.05
    assert "--sigma0 0.05" in provenance["command"]
    first = (out / "anneal.csv").read_text().splitlines()[1].split(",")
    assert float(first[1]) == 0.05  # the start's row holds the initial step size
    annealer = ["anneal", "spider", "--out", str(tmp_path / "a"), "--sigma0", "0.05", "--quiet"]
    assert main(annealer) == 2
    assert "--sigma0 is CMA-ES's step size; add --optimizer cma" in capsys.readouterr().err
