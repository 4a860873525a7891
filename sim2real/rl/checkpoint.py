"""A PPO run's checkpoint: DIR/checkpoint.npz (every array of the learner: networks,
step sizes' moments) and DIR/checkpoint.json (settings, iteration, episode counts, the
random generator's state), each written to a temporary file and renamed."""

from __future__ import annotations

import io
import json
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any

import numpy as np

from sim2real.errors import ConfigError
from sim2real.policy.policy_file import atomic_write_bytes, atomic_write_text
from sim2real.rl.learner import Learner
from sim2real.rl.rollouts import Rollouts
from sim2real.rl.settings import PpoSettings

CHECKPOINT_VERSION = 1
ARRAYS, STATE = "checkpoint.npz", "checkpoint.json"


def save_checkpoint(
    out: Path, learner: Learner, rollouts: Rollouts, iteration: int, rng: np.random.Generator
) -> None:
    """Write the run's state after ``iteration`` iterations (the arrays first: the JSON,
    written last, says a checkpoint is whole)."""
    buffer = io.BytesIO()
    np.savez(buffer, **learner.arrays())
    atomic_write_bytes(Path(out) / ARRAYS, buffer.getvalue())
    settings = {
        k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(learner.settings).items()
    }
    data = {
        "version": CHECKPOINT_VERSION,
        "settings": settings,
        "iteration": iteration,
        "episodes": rollouts.episode_count,
        "finished": rollouts.finished,
        "rng": rng.bit_generator.state,
    }
    atomic_write_text(Path(out) / STATE, json.dumps(data) + "\n")


def load_checkpoint(
    out: Path, data: dict[str, Any], learner: Learner, rollouts: Rollouts, rng: np.random.Generator
) -> int:
    """Restore the state ``read_checkpoint`` read; the iteration it was saved after."""
    with np.load(Path(out) / ARRAYS) as arrays:
        learner.load_arrays({k: arrays[k] for k in arrays.files})
    rollouts.episode_count = int(data["episodes"])
    rollouts.finished = [tuple(f) for f in data["finished"]]
    rng.bit_generator.state = data["rng"]
    return int(data["iteration"])


def read_checkpoint(out: Path) -> tuple[PpoSettings, dict[str, Any]]:
    """The settings and state of the run in ``out``.

    Raises:
        ConfigError: no checkpoint there, or one this version cannot read.
    """
    path = Path(out) / STATE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ConfigError(f"--resume {out}: no {STATE} there; start the run anew") from exc
    except json.JSONDecodeError as exc:
        raise ConfigError(f"{path}: not valid JSON: {exc}") from exc
    if data.get("version") != CHECKPOINT_VERSION:
        raise ConfigError(f"{path}: unknown checkpoint version {data.get('version')!r}")
    if not (Path(out) / ARRAYS).is_file():
        raise ConfigError(f"--resume {out}: {STATE} is there but not {ARRAYS}; start anew")
    known = {f.name for f in fields(PpoSettings)}
    raw = {k: v for k, v in data["settings"].items() if k in known}
    raw["critic_hidden"] = tuple(raw.get("critic_hidden", (64, 64)))
    return PpoSettings(**raw), data
