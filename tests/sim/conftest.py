"""Shared by the simulation tests (and sysid, emulator): servos that deviate, and their log."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import mujoco
import numpy as np

from sim2real.characters import character_dir
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import load_character, policy_params
from sim2real.sim.servo import ServoDeviation, deviate_model, quantize

HIDDEN = ServoDeviation(kp_scale=0.7, friction_scale=2.0, latency_s=0.02)
SETTLE_S = 1.0


def write_log(
    path: Path, deviation: ServoDeviation, seconds: float = 3.0, jitter_s: float = 0.0
) -> None:
    """A deploy-style telemetry CSV of the shipped spider gait on servos that deviate.

    Simulated step by step with one MjData, independently of sysid's batched replay:
    the home pose is held for SETTLE_S, then cycle k's targets go out 1 ms after it
    begins (and take effect up to ``jitter_s`` later, unlogged, as on a real bus) and
    its positions are read (in whole ticks) 0.5 ms after it begins.
    """
    character = load_character("spider")
    scene = character.scene
    model = scene.model
    deviate_model(model, deviation)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, scene.home_key_id)
    params = policy_params(character, load_policy(scene_policy()), "policy.json")
    n = round(seconds / 0.02)
    t = np.arange(n) * 0.02
    targets = character.controller.trajectory(params[None], t)[0]
    dt = model.opt.timestep
    applied = SETTLE_S + t + 0.001 + np.random.default_rng(0).uniform(0.0, jitter_s, n)
    sampled = SETTLE_S + t + 0.00025
    home = scene.home_qpos[scene.joint_qpos_adr]
    positions = np.zeros_like(targets)
    k_sample = 0
    step = 0
    while k_sample < n:
        in_force = np.searchsorted(applied, step * dt, side="right") - 1
        data.ctrl[:] = home if in_force < 0 else targets[in_force]
        mujoco.mj_step(model, data)
        step += 1
        while k_sample < n and round(sampled[k_sample] / dt) == step:
            positions[k_sample] = data.qpos[scene.joint_qpos_adr]
            k_sample += 1
    positions = quantize(positions, 2 * math.pi / 4096)
    names = scene.joint_names
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(
            ["t_s", "cycle", "read_ms", "sent_ms"]
            + [f"target_{j}" for j in names]
            + [f"position_{j}" for j in names]
        )
        for k in range(n):
            writer.writerow([t[k], k, 0.5, 1.0, *targets[k], *positions[k]])


def scene_policy() -> Path:
    return character_dir("spider") / "policy.json"
