"""A run reports to the observers it is handed, in order, and never depends on them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from sim2real.anneal.observers import RunContext, RunObserver
from sim2real.anneal.run import resume_anneal, run_anneal
from sim2real.anneal.settings import AnnealSettings
from sim2real.optim import LogRow


class Recorder(RunObserver):
    """Writes down what the run tells it."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, int]] = []
        self.asked = 0
        self.best: dict | None = None

    def on_start(self, run: RunContext) -> None:
        self.calls.append(("start", run.optimizer.iteration))

    def on_candidates(self, run: RunContext, candidates: np.ndarray) -> None:
        self.asked += len(candidates)

    def on_iteration(self, run: RunContext, rows: list[LogRow]) -> None:
        assert (run.out / "anneal.csv").read_text().count("\n") == rows[-1].iteration + 2
        self.calls.append(("iteration", rows[-1].iteration))

    def on_end(self, run: RunContext) -> None:
        assert (run.out / "checkpoint.json").is_file()
        self.best = run.best_policy().provenance
        self.calls.append(("end", run.optimizer.iteration))


def _settings(out: Path, **kwargs) -> AnnealSettings:
    out.mkdir()
    return AnnealSettings(
        character="spider", out=out, seed=2, iterations=6, episode_seconds=0.2, **kwargs
    )


def test_observers_hear_every_iteration_and_change_nothing(tmp_path: Path) -> None:
    recorder = Recorder()
    watched = run_anneal(_settings(tmp_path / "a"), False, observers=[recorder])
    alone = run_anneal(_settings(tmp_path / "b"), False)
    log = "anneal.csv"
    assert (tmp_path / "a" / log).read_bytes() == (tmp_path / "b" / log).read_bytes()
    assert watched.result.fbest == alone.result.fbest and watched.animated == 0
    assert recorder.calls[0] == ("start", 0) and recorder.calls[-1] == ("end", 6)
    done = [i for kind, i in recorder.calls if kind == "iteration"]
    assert done == sorted(done) and done[0] == 0 and done[-1] == 6
    assert recorder.asked == watched.result.evaluations
    assert recorder.best is not None and recorder.best["iterations_done"] == 6
    assert not (tmp_path / "b" / "anneal.png").exists()  # the plot is an observer's job


def test_resume_rebuilds_the_observers_from_the_checkpoint(tmp_path: Path) -> None:
    settings = _settings(tmp_path / "run", chains=2, save_every=2)
    first = run_anneal(settings, False)
    seen: list[AnnealSettings] = []
    recorder = Recorder()

    def factory(saved: AnnealSettings) -> list[RunObserver]:
        seen.append(saved)
        return [recorder]

    resume_anneal(
        tmp_path / "run", False, observer_factory=factory
    )  # a finished run: no iterations
    assert seen[0].chains == 2 and seen[0].out == tmp_path / "run"
    assert recorder.calls == [("start", 6), ("end", 6)]
    assert recorder.best is not None  # the best of parallel chains is the best chain's
    assert recorder.best["best_fitness"] == first.result.fbest
