"""``sim2real evaluate``: run a policy file for some trials and report distances and falls.

Trial i starts from the home keyframe with uniform joint noise of
``[evaluate] init_noise_rad`` drawn from ``default_rng([seed, i])``; on a terrain
other than flat it also gets its own ground, laid out from ``seed + i``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import load_character, make_runner, policy_params
from sim2real.sim.terrain import check_terrain


@dataclass(frozen=True)
class Evaluation:
    """Per-trial results of one policy."""

    character: str
    terrain: str
    seconds: float
    seeds: list[int]
    distance: np.ndarray
    lateral: np.ndarray
    fitness: np.ndarray
    fell: np.ndarray
    diverged: np.ndarray

    def summary(self) -> dict[str, Any]:
        """The JSON object ``evaluate --json`` prints."""
        return {
            "character": self.character,
            "terrain": self.terrain,
            "trials": len(self.distance),
            "seconds": self.seconds,
            "seeds": self.seeds,
            "distance_mean_m": float(np.mean(self.distance)),
            "distance_min_m": float(np.min(self.distance)),
            "distance_max_m": float(np.max(self.distance)),
            "lateral_mean_m": float(np.mean(self.lateral)),
            "fitness_mean": float(np.mean(self.fitness)),
            "falls": int(np.sum(self.fell)),
            "diverged": int(np.sum(self.diverged)),
            "distance_m": [float(d) for d in self.distance],
        }


def evaluate_policy(
    policy_path: Path,
    terrain: str = "flat",
    trials: int = 5,
    seed: int = 0,
    seconds: float | None = None,
    threads: int = 0,
) -> Evaluation:
    """Run ``trials`` episodes of the policy at ``policy_path`` (see the module docstring)."""
    check_terrain(terrain)
    policy = load_policy(policy_path)
    flat = load_character(policy.character, "flat", 0)
    params = policy_params(flat, policy, policy_path)
    seconds = seconds or flat.config.episode_seconds
    noise_size = flat.config.init_noise_rad
    n_joints = len(flat.scene.joint_names)
    noise = (
        np.stack([np.random.default_rng([seed, i]).uniform(-1, 1, n_joints) for i in range(trials)])
        * noise_size
    )
    seeds = [seed + i for i in range(trials)]
    if terrain == "flat":
        groups = [(flat, list(range(trials)))]
    else:
        groups = [(load_character(policy.character, terrain, s), [i]) for i, s in enumerate(seeds)]
    results: dict[str, np.ndarray] = {
        key: np.zeros(trials) for key in ("distance", "lateral", "fitness", "fell", "diverged")
    }
    for character, rows in groups:
        runner = make_runner(character, len(rows), threads)
        score = runner.run(np.repeat(params[None], len(rows), axis=0), seconds, noise[rows]).score
        for key in results:
            results[key][rows] = getattr(score, key)
    return Evaluation(
        character=flat.name,
        terrain=terrain,
        seconds=seconds,
        seeds=seeds,
        distance=results["distance"],
        lateral=results["lateral"],
        fitness=results["fitness"],
        fell=results["fell"].astype(bool),
        diverged=results["diverged"].astype(bool),
    )
