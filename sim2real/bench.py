"""``sim2real bench``: how close sim2real runs to the physics' own speed, on this machine.

For each character, in one run and on the same machine:

Throughputs are the best of REPEATS timed runs.

- ``raw_steps_per_s``: MuJoCo alone, ``mujoco.batch`` stepping ``nsim`` copies from
  the home keyframe with zero controls, in one ``step`` call, on ``threads`` threads;
- ``eval_steps_per_s``: sim2real's episodes (``EpisodeRunner``) of the same ``nsim``
  and threads with the controller in the loop (the shipped policy when there is one),
  counting the physics steps actually simulated;
- ``ratio``: eval over raw;
- ``threads``: eval throughput at 1, 2, ... threads up to ``threads``;
- ``anneal_iterations_per_s``: a short annealing run, end to end (files included).

And ``bus``: the write-all + read-all cycle of the deploy loop through
dynamixel_sdk against the virtual servo chain with wire timing, back to back,
beside the limit the rig's baud rate sets (hal/bus_bench.py).
"""

from __future__ import annotations

import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from mujoco import batch as mj_batch

from sim2real.characters import available_characters
from sim2real.sim.character import Character, load_character
from sim2real.sim.timing import bench_params, timed_eval

#: each throughput is the best of this many timed runs: the shared machines pause
#: processes for tens of milliseconds now and then, which only ever slows a run down
REPEATS = 5


def raw_steps_per_s(
    character: Character, nsim: int, threads: int, steps: int, repeats: int = REPEATS
) -> float:
    """Physics steps per second of MuJoCo's batch alone, zero controls (best of repeats)."""
    batch = mj_batch.Batch(character.scene.model, nsim, threads)
    ids = np.arange(nsim)
    best = 0.0
    for _ in range(repeats):
        batch.reset(ids, keyframe=character.scene.home_key_id)
        batch.bind("ctrl")[:] = 0.0
        started = time.perf_counter()
        batch.step(nstep=steps)
        best = max(best, nsim * steps / (time.perf_counter() - started))
    return best


def eval_steps_per_s(
    character: Character,
    params: np.ndarray,
    nsim: int,
    threads: int,
    seconds: float,
    repeats: int = REPEATS,
) -> float:
    """Physics steps per second of sim2real's episodes, controller in the loop (best of
    repeats), counting the steps actually simulated."""
    run = timed_eval(character, params, nsim, threads, seconds)
    return max(run() for _ in range(repeats))


def anneal_iterations_per_s(name: str, iterations: int, seconds: float, threads: int) -> float:
    """Iterations per second of a short ``sim2real anneal`` run (logging and files included)."""
    from sim2real.anneal.run import run_anneal
    from sim2real.anneal.settings import AnnealSettings
    from sim2real.viz.run_observers import build_observers

    with tempfile.TemporaryDirectory() as tmp:
        settings = AnnealSettings(
            character=name,
            out=Path(tmp),
            iterations=iterations,
            episode_seconds=seconds,
            threads=threads,
            candidates=max(1, min(threads, 4)),
            save_every=10**9,
        )
        run = run_anneal(settings, progress=False, observers=build_observers(settings))
    return run.result.iterations / run.wall_seconds


def bench_model(
    name: str, nsim: int, threads: int, seconds: float, iterations: int
) -> dict[str, Any]:
    """The figures of one character (see the module docstring)."""
    character = load_character(name)
    params, source = bench_params(character)
    steps = round(seconds / character.config.sim_dt)
    raw = raw_steps_per_s(character, nsim, threads, steps)
    scaling = {
        str(t): eval_steps_per_s(character, params, nsim, t, seconds) for t in range(1, threads + 1)
    }
    evaluation = scaling[str(threads)]
    return {
        "raw_steps_per_s": raw,
        "eval_steps_per_s": evaluation,
        "ratio": evaluation / raw,
        "threads": scaling,
        "anneal_iterations_per_s": anneal_iterations_per_s(name, iterations, seconds, threads),
        "params": source,
        "controller": character.controller.type_name,
        "nsim": nsim,
        "episode_seconds": seconds,
    }


def bench_bus(seconds: float = 3.0) -> dict[str, Any]:
    """The deploy cycle through dynamixel_sdk on the virtual chain, with wire timing."""
    from sim2real.connect import EmulatorOptions, open_bus
    from sim2real.hal.bus_bench import bus_limit_hz, measure_cycles
    from sim2real.rig import default_rig_path, load_rig

    rig = load_rig(default_rig_path())
    with open_bus(rig, emulator=EmulatorOptions(wire_timing=True)) as bus:
        report = measure_cycles(bus, rig, 0.0, seconds)
    # the limit of the traffic it sent (its state bytes, the servos' Return Delay Times)
    limit = bus_limit_hz(rig, report["state_bytes"], list(report["return_delay_us"].values()))
    return {
        **report,
        "servos": len(rig.joint_names),
        "baud": rig.baud,
        "bus_limit_hz": limit,
        "fraction_of_limit": report["rate_hz"] / limit,
        "control_rate_hz": rig.control_rate_hz,
    }


def run_bench(
    models: list[str] | None = None,
    nsim: int = 16,
    threads: int | None = None,
    seconds: float = 4.0,
    iterations: int = 60,
    bus: bool = True,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Every figure, as the JSON object ``sim2real bench --json`` prints."""
    threads = threads or os.cpu_count() or 1
    report: dict[str, Any] = {
        "machine": {"cpus": os.cpu_count(), "threads": threads},
        "models": {},
    }
    for name in models or available_characters():
        if progress:
            progress(name)
        report["models"][name] = bench_model(name, nsim, threads, seconds, iterations)
    if bus:
        if progress:
            progress("bus")
        report["bus"] = bench_bus()
    return report
