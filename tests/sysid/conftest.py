"""Fixtures of the sysid tests: a deploy log made by servos that deviate (tests/sim)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.sim.conftest import HIDDEN, write_log


@pytest.fixture(scope="module")
def hidden_log(tmp_path_factory) -> Path:
    """3 s of the shipped spider gait on the HIDDEN servos, as a deploy --log CSV."""
    path = tmp_path_factory.mktemp("sysid") / "run.csv"
    write_log(path, HIDDEN)
    return path
