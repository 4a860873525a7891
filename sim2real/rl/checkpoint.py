"""A PPO run's checkpoint: DIR/checkpoint.npz, one file written to a temporary name and
renamed, so it is whole or absent. It holds every array of the learner (networks, the
optimizers' moments) and, as the JSON text ``state``, the settings, the iteration, the
episode counts, the seconds the run has taken and the random generator's state.
DIR/checkpoint.json is a readable copy of that state, written after it; a resume reads
the NPZ only."""

from __future__ import annotations

import io
import json
import zipfile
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
    out: Path,
    learner: Learner,
    rollouts: Rollouts,
    iteration: int,
    rng: np.random.Generator,
    seconds: float,
) -> None:
    """Write the run's state after ``iteration`` iterations and ``seconds`` of running."""
    settings = {
        k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(learner.settings).items()
    }
    state = {
        "version": CHECKPOINT_VERSION,
        "settings": settings,
        "iteration": iteration,
        "seconds": seconds,
        "episodes": rollouts.episode_count,
        "finished": rollouts.finished,
        "rng": rng.bit_generator.state,
    }
    text = json.dumps(state)
    buffer = io.BytesIO()
    np.savez(buffer, state=np.array(text), **learner.arrays())
    atomic_write_bytes(Path(out) / ARRAYS, buffer.getvalue())
    atomic_write_text(Path(out) / STATE, text + "\n")


def load_checkpoint(
    data: dict[str, Any], learner: Learner, rollouts: Rollouts, rng: np.random.Generator
) -> int:
    """Restore the state ``read_checkpoint`` read; the iteration it was saved after."""
    learner.load_arrays(data["arrays"])
    rollouts.episode_count = int(data["episodes"])
    rollouts.finished = [tuple(f) for f in data["finished"]]
    rng.bit_generator.state = data["rng"]
    return int(data["iteration"])


def read_checkpoint(out: Path) -> tuple[PpoSettings, dict[str, Any]]:
    """The settings and state (its ``arrays`` among them) of the run in ``out``; the
    settings' ``out`` is ``out``, wherever the run was started.

    Raises:
        ConfigError: no checkpoint there, or one that is damaged or of another version.
    """
    path = Path(out) / ARRAYS
    if not path.is_file():
        raise ConfigError(f"--resume {out}: no {ARRAYS} there; start the run anew")
    try:
        with np.load(path) as npz:
            arrays = {k: npz[k] for k in npz.files}
        data = json.loads(str(arrays.pop("state")))
        if data.get("version") != CHECKPOINT_VERSION:
            raise ConfigError(f"{path}: unknown checkpoint version {data.get('version')!r}")
        known = {f.name for f in fields(PpoSettings)}
        raw = {k: v for k, v in data["settings"].items() if k in known}
        raw["critic_hidden"] = tuple(raw.get("critic_hidden", (64, 64)))
        for key in ("hidden", "start_speed"):
            if raw.get(key) is not None:
                raw[key] = tuple(raw[key])
        for key in ("observe", "penalize"):
            raw[key] = tuple((str(n), float(v)) for n, v in raw.get(key, ()))
        raw["out"] = str(out)
        settings = PpoSettings(**raw)
        for key in ("iteration", "episodes", "finished", "rng"):
            data[key]
    except (OSError, ValueError, KeyError, TypeError, AttributeError, zipfile.BadZipFile) as exc:
        raise ConfigError(
            f"{path}: not a whole checkpoint ({type(exc).__name__}: {exc}); start the run anew"
        ) from exc
    data["arrays"] = arrays
    return settings, data
