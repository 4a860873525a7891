"""The vector env's physics steps per second beside ``sim2real bench``'s eval figure.

``python -m sim2real.envs.throughput [--models spider cyclist] [--nsim 16] [--threads N]``
prints, per character, on the same ``nsim`` and threads (best of bench.py's REPEATS):

- ``env_steps_per_s``: ``Sim2RealVectorEnv.step`` driven by the same policy (its targets
  normalized to actions; the FDC's computed up front, as ``EpisodeRunner`` does), physics
  steps per second (an episode that ended goes on after its autoreset);
- ``eval_steps_per_s``: ``EpisodeRunner``'s, measured as ``sim2real bench`` measures its
  eval figure (sim/timing.py ``timed_eval``, which bench.py's ``eval_steps_per_s`` calls:
  the shipped policy in the loop, open loop for the FDC);
- ``ratio``: env over eval.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable

import numpy as np

from sim2real.envs.vector import Sim2RealVectorEnv
from sim2real.sim.character import Character, load_character
from sim2real.sim.timing import bench_params, timed_eval

#: each figure is the best of this many timed runs (bench.py takes 5), the env's and the
#: runner's taken in turns: the shared machines pause processes for tens of milliseconds
#: now and then, which only ever slows a run down, and turns spread that over both
REPEATS = 7


def env_episode(
    character: Character, params: np.ndarray, nsim: int, threads: int, seconds: float
) -> Callable[[], float]:
    """One timed episode of the vector env, driven by the same policy as the eval figure
    (its targets normalized to actions): returns its physics steps per second."""
    vec = Sim2RealVectorEnv(nsim, character.config.folder, seconds=seconds, threads=threads)
    controller, episodes = character.controller, vec.episodes
    batch = np.repeat(params[None], nsim, axis=0)
    n_task = len(character.task.observation_names)
    steps, dt = episodes.length, character.config.control_dt
    planned = None
    if controller.open_loop:  # the FDC: its whole episode of actions up front
        targets = controller.trajectory(params[None], np.arange(steps) * dt)[0]
        planned = (targets - episodes.center) / episodes.half_range

    def run() -> float:
        obs, _ = vec.reset(seed=0)
        started = time.perf_counter()
        for k in range(steps):
            if planned is not None:
                action = np.broadcast_to(planned[k], (nsim, len(planned[k])))
            else:
                t = np.full(nsim, k * dt)
                targets = controller.targets(batch, obs[:, :n_task], t)
                action = (targets - episodes.center) / episodes.half_range
            obs = vec.step(action)[0]
        return nsim * steps * episodes.n_substeps / (time.perf_counter() - started)

    run()  # warm-up
    return run


def compare(name: str, nsim: int, threads: int, seconds: float) -> dict[str, float | str]:
    """Both figures of one character, best of REPEATS each, taken in turns."""
    character = load_character(name)
    params, _ = bench_params(character)
    env = env_episode(character, params, nsim, threads, seconds)
    evaluation = timed_eval(character, params, nsim, threads, seconds)
    best_env = best_eval = 0.0
    for _ in range(REPEATS):
        best_env, best_eval = max(best_env, env()), max(best_eval, evaluation())
    return {
        "env_steps_per_s": best_env,
        "eval_steps_per_s": best_eval,
        "ratio": best_env / best_eval,
        "controller": character.controller.type_name,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=["spider", "cyclist", "snowboarder"])
    parser.add_argument("--nsim", type=int, default=16)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()

    report = {name: compare(name, args.nsim, args.threads, args.seconds) for name in args.models}
    print(json.dumps({"nsim": args.nsim, "threads": args.threads, "models": report}))


if __name__ == "__main__":
    main()
