"""The UIs of a run are observers built from its settings."""

from __future__ import annotations

from pathlib import Path

from sim2real.anneal.settings import AnnealSettings
from sim2real.viz.run_observers import (
    CandidateWindow,
    FinalPlot,
    LiveFiles,
    WebPage,
    build_observers,
)


def test_the_settings_pick_the_observers(tmp_path: Path) -> None:
    base = AnnealSettings(character="spider", out=tmp_path / "run")
    assert [type(o) for o in build_observers(base)] == [FinalPlot]
    live = build_observers(AnnealSettings(character="spider", out=tmp_path, live_dir=tmp_path))
    assert [type(o) for o in live] == [LiveFiles, FinalPlot]
    web = build_observers(AnnealSettings(character="spider", out=tmp_path / "run", visual="web"))
    assert [type(o) for o in web] == [WebPage, FinalPlot]
    assert web[0].live.live_dir == tmp_path / "run" / "live"  # the page drives its files
    window = AnnealSettings(character="spider", out=tmp_path, visual="window", visual_every=3)
    observers = build_observers(window)
    assert isinstance(observers[0], CandidateWindow) and observers[0].every == 3
