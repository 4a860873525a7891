"""The quick-start pipeline (``sim2real.demo``): every stage runs and hands on its result."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest

from sim2real.demo import demo_command, demo_rate, run_demo


def test_the_compressed_schedule_ends_at_the_final_temperature() -> None:
    assert demo_rate(1000) ** 1000 == pytest.approx(0.001)


def test_run_demo_anneals_exports_and_dry_runs(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    stages: list[str] = []
    result = run_demo(
        out,
        iterations=8,
        seed=7,
        candidates=2,
        progress=False,
        on_stage=lambda stage, data: stages.append(stage),
        dry_run_seconds=1.0,
    )
    assert stages == ["command", "annealed", "simulated", "exported", "dry-run", "dry-run-done"]
    assert result.ok and result.dry_run["torque_off_verified"]
    assert result.dry_run["cycles"] + result.dry_run["skipped_cycles"] >= 40  # 1 s at 50 Hz
    assert result.export_error_rad < 1e-5 and result.onnx_path.is_file()
    assert result.simulated["trials"] == 3 and result.shipped is not None
    policy = json.loads((out / "policy.json").read_text())
    assert policy["provenance"]["command"] == shlex.join(demo_command(out, 8, 7))
    assert (out / "dry_run.csv").read_text().count("\n") > 10
