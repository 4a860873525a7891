"""Shared fixtures: the bundled spider and its rig, a copy of its model folder to break."""

from __future__ import annotations

import os

# headless test machines render offscreen through EGL (set before mujoco is imported)
if not os.environ.get("DISPLAY"):
    os.environ.setdefault("MUJOCO_GL", "egl")

import shutil
from pathlib import Path

import pytest

from sim2real.characters import character_dir
from sim2real.rig import RigConfig, default_rig_path, load_rig
from sim2real.sim.character import Character, load_character

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session")
def spider() -> Character:
    """The bundled spider on flat ground."""
    return load_character("spider")


@pytest.fixture(scope="session")
def rig() -> RigConfig:
    """The bundled spider rig (hardware/spider_rig.toml)."""
    return load_rig(default_rig_path())


@pytest.fixture()
def spider_copy(tmp_path: Path) -> Path:
    """A private copy of models/spider, safe to edit."""
    folder = tmp_path / "spider"
    shutil.copytree(character_dir("spider"), folder)
    return folder
