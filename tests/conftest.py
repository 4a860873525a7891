"""Shared fixtures: the bundled spider, a copy of its model folder to break, the CLI."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from sim2real.characters import character_dir
from sim2real.sim.character import Character, load_character

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def spider() -> Character:
    """The bundled spider on flat ground."""
    return load_character("spider")


@pytest.fixture()
def spider_copy(tmp_path: Path) -> Path:
    """A private copy of models/spider, safe to edit."""
    folder = tmp_path / "spider"
    shutil.copytree(character_dir("spider"), folder)
    return folder
