"""What ``sim2real bench`` times, for whoever else compares against it.

``bench_params``: the parameters a character is benchmarked with (its shipped policy's,
or the controller's initial ones); ``timed_eval``: one warmed-up ``EpisodeRunner`` batch
of them, each call a timed run. bench.py takes the best of several calls for its
``eval_steps_per_s``; envs/throughput.py takes them in turns with the vector env's.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from sim2real.characters import character_dir
from sim2real.errors import Sim2RealError
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import Character, make_runner, policy_params


def bench_params(character: Character) -> tuple[np.ndarray, str]:
    """The shipped policy's parameters (or the controller's initial ones), and which."""
    shipped = character_dir(character.name) / "policy.json"
    if shipped.is_file():
        try:
            return policy_params(character, load_policy(shipped), shipped), "shipped policy"
        except Sim2RealError:
            pass
    return character.controller.initial_params(np.random.default_rng(0)), "initial parameters"


def timed_eval(
    character: Character, params: np.ndarray, nsim: int, threads: int, seconds: float
) -> Callable[[], float]:
    """A batch of ``nsim`` episodes of ``params`` (controller in the loop), warmed up;
    each call runs it once and returns its physics steps per second, counting the steps
    actually simulated."""
    runner = make_runner(character, nsim, threads)
    batch_params = np.repeat(params[None], nsim, axis=0)
    runner.run(batch_params, min(seconds, 0.2))  # warm-up: first-touch allocations

    def run() -> float:
        started = time.perf_counter()
        episodes = runner.run(batch_params, seconds)
        wall = time.perf_counter() - started
        return float(episodes.steps.sum()) * character.config.n_substeps / wall

    return run
