"""anneal.csv: exact numbers, flushed per iteration, cut back to its checkpoint on resume."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim2real.anneal.log import CSV_COLUMNS, RunLog
from sim2real.errors import ConfigError
from sim2real.optim import LogRow


def _row(i: int) -> LogRow:
    return LogRow(i, 1.0 / 3.0, -0.1 * i, 0.1, i % 2 == 0, 0.2)


def test_rows_are_written_exactly_and_flushed(tmp_path: Path) -> None:
    with RunLog(tmp_path) as log:
        log.write([_row(0), _row(1)])
        lines = (tmp_path / "anneal.csv").read_text().splitlines()  # before closing
    assert lines[0] == ",".join(CSV_COLUMNS)
    assert lines[2] == f"1,{1.0 / 3.0!r},-0.1,0.1,0,0.2"


def test_resuming_cuts_the_log_back_to_the_checkpoint(tmp_path: Path) -> None:
    with RunLog(tmp_path) as log:
        log.write([_row(i) for i in range(5)])
    with RunLog(tmp_path, keep_rows=2) as log:
        log.write([_row(7)])
    lines = (tmp_path / "anneal.csv").read_text().splitlines()
    assert len(lines) == 4 and lines[-1].startswith("7,")


def test_a_log_shorter_than_its_checkpoint_is_refused(tmp_path: Path) -> None:
    with RunLog(tmp_path) as log:
        log.write([_row(0)])
    with pytest.raises(ConfigError, match="shorter than its checkpoint"):
        RunLog(tmp_path, keep_rows=3)
