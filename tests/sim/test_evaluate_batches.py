"""evaluate_policy rides the trials of a seeded terrain in batches of layouts, each
simulation on its own model: every ride comes out as it does alone."""

import numpy as np
import pytest

import sim2real.sim.evaluate as evaluate
from sim2real.characters import character_dir
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import make_runner, policy_params

SPIDER = character_dir("spider") / "policy.json"


def _alone(trials: int, seed: int, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Each trial's distance and fall, its layout in a batch of one."""
    policy = load_policy(SPIDER)
    flat = evaluate._load(policy.character, policy, "flat", 0, SPIDER)
    params = policy_params(flat, policy, SPIDER)
    starts = evaluate.start_offsets(flat, trials, seed)
    distance, fell = np.zeros(trials), np.zeros(trials, dtype=bool)
    for i in range(trials):
        character = evaluate._load(policy.character, policy, "rough", seed + i, SPIDER)
        noise = evaluate.trial_noise(flat, seed, i)[None]
        batch = make_runner(character, 1, 1).run(params[None], seconds, noise, starts.take([i]))
        distance[i], fell[i] = batch.score.distance[0], batch.score.fell[0]
    return distance, fell


def test_batched_layouts_ride_as_each_does_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(evaluate, "LAYOUTS_PER_BATCH", 2)  # 3 trials: batches of 2 and 1
    result = evaluate.evaluate_policy(SPIDER, "rough", trials=3, seed=2000, seconds=1.0)
    distance, fell = _alone(3, 2000, 1.0)
    assert np.array_equal(result.distance, distance)  # bit for bit
    assert np.array_equal(result.fell, fell)
    assert len(set(distance.tolist())) == 3  # three layouts, three different rides
