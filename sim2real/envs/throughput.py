"""The vector env's physics steps per second beside ``sim2real bench``'s eval figure.

``python -m sim2real.envs.throughput [--models spider cyclist] [--nsim 16] [--threads N]``
prints, per character, on the same ``nsim`` and threads (best of bench.py's REPEATS):

- ``env_steps_per_s``: ``Sim2RealVectorEnv.step`` driven by the same policy (its targets
  normalized to actions; the FDC's computed up front, as ``EpisodeRunner`` does), physics
  steps per second (an episode that ended goes on after its autoreset);
- ``eval_steps_per_s``: ``EpisodeRunner``'s, as ``sim2real bench`` measures it (shipped
  policy in the loop: open loop for the FDC);
- ``ratio``: env over eval.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from sim2real.bench import REPEATS, bench_params, eval_steps_per_s
from sim2real.envs.vector import Sim2RealVectorEnv
from sim2real.sim.character import Character, load_character


def env_steps_per_s(
    character: Character, params: np.ndarray, nsim: int, threads: int, seconds: float
) -> float:
    """Physics steps per second of the vector env over one episode of ``seconds`` [s],
    driven by the same policy as the eval figure (its targets normalized to actions)."""
    vec = Sim2RealVectorEnv(nsim, character.config.folder, seconds=seconds, threads=threads)
    controller, episodes = character.controller, vec.episodes
    batch = np.repeat(params[None], nsim, axis=0)
    n_task = len(character.task.observation_names)
    steps, dt = episodes.length, character.config.control_dt
    planned = None
    if controller.open_loop:  # the FDC: its whole episode of actions up front
        targets = controller.trajectory(params[None], np.arange(steps) * dt)[0]
        planned = (targets - episodes.center) / episodes.half_range

    def episode() -> None:
        obs, _ = vec.reset(seed=0)
        for k in range(steps):
            if planned is not None:
                action = np.broadcast_to(planned[k], (nsim, len(planned[k])))
            else:
                t = np.full(nsim, k * dt)
                targets = controller.targets(batch, obs[:, :n_task], t)
                action = (targets - episodes.center) / episodes.half_range
            obs = vec.step(action)[0]

    episode()  # warm-up: first-touch allocations
    best = 0.0
    for _ in range(REPEATS):
        started = time.perf_counter()
        episode()
        best = max(best, nsim * steps * episodes.n_substeps / (time.perf_counter() - started))
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--models", nargs="+", default=["spider", "cyclist", "snowboarder"])
    parser.add_argument("--nsim", type=int, default=16)
    parser.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--seconds", type=float, default=4.0)
    args = parser.parse_args()

    report = {}
    for name in args.models:
        character = load_character(name)
        params, _ = bench_params(character)
        evaluation = eval_steps_per_s(character, params, args.nsim, args.threads, args.seconds)
        env = env_steps_per_s(character, params, args.nsim, args.threads, args.seconds)
        report[name] = {
            "env_steps_per_s": env,
            "eval_steps_per_s": evaluation,
            "ratio": env / evaluation,
            "controller": character.controller.type_name,
        }
    print(json.dumps({"nsim": args.nsim, "threads": args.threads, "models": report}))


if __name__ == "__main__":
    main()
