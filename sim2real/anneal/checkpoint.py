"""Checkpoints of an annealing run: DIR/checkpoint.json, written atomically.

A checkpoint holds the run's settings, the chain's state (current and best
parameters and fitness, iteration = position in the schedule, which is also the
random-number state, see Annealer.state) and the counters of the run so far. The
run's anneal.csv is flushed before each checkpoint, so on resume it is cut back
to the checkpoint's row count and continued: a run killed with SIGKILL and then
resumed ends with the same policy and the same anneal.csv as one never stopped.
"""

from __future__ import annotations

import json
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

from sim2real.errors import ConfigError
from sim2real.policy.policy_file import atomic_write_text

CHECKPOINT_VERSION = 1
FILE = "checkpoint.json"


def save_checkpoint(out: Path, settings: Any, annealer_state: dict, counters: dict) -> None:
    settings_data = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(settings).items()}
    data = {
        "version": CHECKPOINT_VERSION,
        "settings": settings_data,
        "annealer": annealer_state,
        "counters": counters,
    }
    atomic_write_text(Path(out) / FILE, json.dumps(data) + "\n")


def load_checkpoint(run_dir: Path, settings_type: type) -> tuple[Any, dict, dict]:
    """(settings, annealer state, counters) of the run in ``run_dir``."""
    path = Path(run_dir) / FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ConfigError(
            f"--resume {run_dir}: no {FILE} there; only runs that saved a checkpoint resume"
        ) from exc
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON: {exc}") from exc
    if data.get("version") != CHECKPOINT_VERSION:
        raise ConfigError(f"{path}: unknown checkpoint version {data.get('version')!r}")
    known = {f.name for f in fields(settings_type)}
    raw = {k: v for k, v in data["settings"].items() if k in known}
    raw["out"] = Path(raw["out"])
    return settings_type(**raw), data["annealer"], data["counters"]
