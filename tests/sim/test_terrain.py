"""Terrains: the same seed gives the same ground; slope tilts gravity; rolling starts flat."""

from __future__ import annotations

import numpy as np

from sim2real.characters import character_dir
from sim2real.config import load_task
from sim2real.sim.scene import load_scene


def _scene(name: str, terrain: str, seed: int):
    return load_scene(load_task(character_dir(name)), terrain, seed)


def test_slope_draws_an_incline_from_the_seed() -> None:
    angles = []
    for seed in (1, 2):
        g = _scene("cyclist", "slope", seed).model.opt.gravity
        assert np.linalg.norm(g) == np.linalg.norm(_scene("cyclist", "flat", 0).model.opt.gravity)
        angles.append(np.degrees(np.arctan2(g[0], -g[2])))
    assert all(1.0 <= a <= 6.0 for a in angles) and angles[0] != angles[1]
    assert np.array_equal(
        _scene("cyclist", "slope", 1).model.opt.gravity,
        _scene("cyclist", "slope", 1).model.opt.gravity,
    )


def test_rolling_heightfield_is_flat_at_the_start_and_hilly_beyond() -> None:
    model = _scene("cyclist", "rolling", 3).model
    hfield = model.hfield("rolling")
    nrow, ncol = int(hfield.nrow[0]), int(hfield.ncol[0])
    height = model.hfield_data[: nrow * ncol].reshape(nrow, ncol) * hfield.size[2]
    half_x, half_y = hfield.size[:2]
    center = model.geom("rolling").pos
    x = np.linspace(-half_x, half_x, ncol) + center[0]
    y = np.linspace(-half_y, half_y, nrow) + center[1]
    r = np.hypot(*np.meshgrid(x, y))
    assert np.all(height[r < 5.0] == 0.0)  # flat_start = 5 m
    assert height[r > 10.0].max() > 0.2  # 0.3 m peak to peak further out
    again = _scene("cyclist", "rolling", 3).model
    assert np.array_equal(again.hfield_data, model.hfield_data)
