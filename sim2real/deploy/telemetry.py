"""Telemetry of a deploy run: one CSV row per control cycle, flushed as it is written.

Columns: t_s (since the loop started), cycle, period_ms (since the previous
cycle), work_ms (read -> act -> write), overrun (1 when the cycle ended after its
deadline), read_ms (when the state read returned) and sent_ms (when the targets'
sync write went out), both after the cycle began; then target_<joint> [rad],
position_<joint> [rad] and load_<joint> (fraction of stall torque) for every
joint; then the last health reading: max_temperature_c, min_voltage_v. A killed
process leaves every row written so far; the file is plain CSV for numpy, pandas
or a spreadsheet. ``sim2real sysid`` and ``sim2real compare`` read it.
"""

from __future__ import annotations

import csv
from collections.abc import Sequence
from pathlib import Path
from typing import IO

from sim2real.errors import ConfigError


class TelemetryWriter:
    """Appends cycle rows to a CSV file (or discards them when ``path`` is None)."""

    def __init__(self, path: Path | None, joint_names: Sequence[str]) -> None:
        self.path = Path(path) if path else None
        self.joint_names = list(joint_names)
        self._handle: IO[str] | None = None
        if self.path is None:
            return
        if self.path.suffix.lower() != ".csv":
            raise ConfigError(f"--log {self.path}: telemetry is written as CSV; name it *.csv")
        try:
            self._handle = open(self.path, "w", newline="", encoding="utf-8")  # noqa: SIM115
        except OSError as exc:
            raise ConfigError(f"--log {self.path}: cannot write it ({exc.strerror})") from exc
        self._writer = csv.writer(self._handle)
        self._writer.writerow(self.columns)
        self._handle.flush()

    @property
    def columns(self) -> list[str]:
        names = self.joint_names
        return (
            ["t_s", "cycle", "period_ms", "work_ms", "overrun", "read_ms", "sent_ms"]
            + [f"target_{n}" for n in names]
            + [f"position_{n}" for n in names]
            + [f"load_{n}" for n in names]
            + ["max_temperature_c", "min_voltage_v"]
        )

    def write(
        self,
        t: float,
        cycle: int,
        period_ms: float,
        work_ms: float,
        overrun: bool,
        targets: Sequence[float],
        positions: Sequence[float],
        loads: Sequence[float],
        temperature: float,
        voltage: float,
        read_ms: float = float("nan"),
        sent_ms: float = float("nan"),
    ) -> None:
        if self._handle is None:
            return
        row = [f"{t:.5f}", cycle, f"{period_ms:.3f}", f"{work_ms:.3f}", int(overrun)]
        row += [f"{read_ms:.3f}", f"{sent_ms:.3f}"]
        row += [f"{v:.5f}" for v in targets]
        row += [f"{v:.5f}" for v in positions]
        row += [f"{v:.4f}" for v in loads]
        row += [f"{temperature:.1f}", f"{voltage:.2f}"]
        self._writer.writerow(row)
        self._handle.flush()

    def close(self) -> None:
        if self._handle is not None:
            self._handle.close()
            self._handle = None
