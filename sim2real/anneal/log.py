"""anneal.csv, the run's log: one row per iteration, flushed as it goes.

Floats are written with ``repr`` so the log holds the exact numbers (two runs with the
same seed give byte-identical logs). On resume the log is cut back to the rows its
checkpoint covers and continued.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import IO

from sim2real.errors import ConfigError
from sim2real.optim import LogRow

FILE = "anneal.csv"
CSV_COLUMNS = (
    "iteration",
    "temperature",
    "fitness",
    "best_fitness",
    "accepted",
    "candidate_fitness",
)


class RunLog:
    """DIR/anneal.csv, opened for writing: new (with its header), or, resuming, cut back to
    its header and the ``keep_rows`` rows the checkpoint covers and continued.

    A context manager, like ``open``; ``write`` appends the rows of an iteration and flushes.
    """

    def __init__(self, out: Path, keep_rows: int = 0) -> None:
        self.path = Path(out) / FILE
        self._handle = _open_log(self.path, int(keep_rows))
        self._writer = csv.writer(self._handle)
        if keep_rows == 0:
            self._writer.writerow(CSV_COLUMNS)

    def write(self, rows: list[LogRow]) -> None:
        """Append ``rows`` and flush them to the file."""
        for row in rows:
            self._writer.writerow(
                [
                    row.iteration,
                    repr(row.temperature),
                    repr(row.fitness),
                    repr(row.best_fitness),
                    int(row.accepted),
                    repr(row.candidate_fitness),
                ]
            )
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _open_log(path: Path, keep_rows: int) -> IO[str]:
    """anneal.csv for writing: new, or (resuming) cut back to its header + ``keep_rows``."""
    if keep_rows == 0:
        return open(path, "w", newline="", encoding="utf-8")
    with open(path, "rb+") as raw:
        for _ in range(keep_rows + 1):  # the header, then the rows the checkpoint covers
            if not raw.readline():
                raise ConfigError(f"{path}: shorter than its checkpoint; the run cannot resume")
        raw.truncate(raw.tell())
    return open(path, "a", newline="", encoding="utf-8")
