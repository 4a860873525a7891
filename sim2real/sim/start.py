"""Perturbed starts: turn, lean and speed the character's home state (held-out trials).

The root (a free joint) is turned by ``yaw`` about the world z axis and leaned by
``roll`` about its own forward (x) axis; its linear velocity turns with it. A
``speed`` [m/s] rescales the whole home velocity (root and joints, so wheels keep
rolling without slip) to that floor speed; NaN keeps the home speed. ``shift_y``
[m] moves the start across the floor (world y). All angles in rad.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim2real.config import AnnealConfig


@dataclass(frozen=True)
class StartOffsets:
    """Per-episode start perturbations, each of shape (B,).

    Attributes:
        yaw: turn about the world z axis [rad].
        roll: lean about the root's forward axis [rad].
        speed: floor speed [m/s] of the root at the start; NaN keeps the home speed.
        shift_y: move along the world y axis [m].
    """

    yaw: np.ndarray
    roll: np.ndarray
    speed: np.ndarray
    shift_y: np.ndarray | None = None

    def take(self, rows: np.ndarray | list[int]) -> StartOffsets:
        """The offsets of some episodes."""
        shift = None if self.shift_y is None else self.shift_y[rows]
        return StartOffsets(self.yaw[rows], self.roll[rows], self.speed[rows], shift)

    def tile(self, n: int) -> StartOffsets:
        """These offsets repeated for n candidates: (n * B,), candidate-major."""
        shift = None if self.shift_y is None else np.tile(self.shift_y, n)
        return StartOffsets(
            np.tile(self.yaw, n), np.tile(self.roll, n), np.tile(self.speed, n), shift
        )


def training_starts(anneal: AnnealConfig, seed: int) -> StartOffsets | None:
    """The starts every candidate of a run rides (``[anneal] episodes_per_candidate``).

    Episode 0 is the home keyframe; the others are drawn from ``default_rng([seed, 7])``
    once, so that every candidate meets the same starts. None when there is one episode.
    """
    n = anneal.episodes_per_candidate
    if n == 1:
        return None
    rng = np.random.default_rng([seed, 7])
    yaw = rng.uniform(-1.0, 1.0, n) * anneal.start_heading_rad
    shift = rng.uniform(-1.0, 1.0, n) * anneal.start_lateral_m
    speed = np.full(n, np.nan)
    if anneal.start_speed is not None:
        speed = rng.uniform(*anneal.start_speed, n)
    yaw[0], shift[0], speed[0] = 0.0, 0.0, np.nan
    return StartOffsets(yaw, np.zeros(n), speed, shift)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of w x y z quaternions, batched over the leading axes."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def apply_start(
    qpos: np.ndarray,
    qvel: np.ndarray,
    root_qpos_adr: int,
    root_qvel_adr: int,
    offsets: StartOffsets,
) -> None:
    """Perturb (B, nq) ``qpos`` and (B, nv) ``qvel`` in place (see the module docstring)."""
    yaw, roll = offsets.yaw, offsets.roll
    zeros = np.zeros_like(yaw)
    turn = np.stack([np.cos(yaw / 2), zeros, zeros, np.sin(yaw / 2)], axis=-1)
    lean = np.stack([np.cos(roll / 2), np.sin(roll / 2), zeros, zeros], axis=-1)
    q = slice(root_qpos_adr + 3, root_qpos_adr + 7)
    qpos[:, q] = quat_multiply(turn, quat_multiply(qpos[:, q], lean))
    if offsets.shift_y is not None:
        qpos[:, root_qpos_adr + 1] += offsets.shift_y

    v = slice(root_qvel_adr, root_qvel_adr + 3)
    home_speed = np.hypot(qvel[:, root_qvel_adr], qvel[:, root_qvel_adr + 1])
    wanted = np.where(np.isnan(offsets.speed), home_speed, offsets.speed)
    scale = np.where(home_speed > 1e-9, wanted / np.maximum(home_speed, 1e-9), 1.0)
    qvel *= scale[:, None]
    c, s = np.cos(yaw), np.sin(yaw)
    vx, vy = qvel[:, v.start].copy(), qvel[:, v.start + 1].copy()
    qvel[:, v.start] = c * vx - s * vy
    qvel[:, v.start + 1] = s * vx + c * vy
