"""Terrains, composed into a scene with MjSpec: flat, rough (buried bumps), obstacles.

Each terrain is a function ``(spec, params, seed) -> None`` that adds static geoms
to the scene's worldbody. Parameters come from the task's ``[terrain.<name>]``
table; the layout is drawn from ``seed`` so that the same seed gives the same
ground. All sizes in metres.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sim2real.config import TomlTable
from sim2real.errors import ConfigError

TerrainBuilder = Callable[[mujoco.MjSpec, TomlTable, np.random.Generator], None]

_BUMP_RGBA = (0.45, 0.4, 0.35, 1.0)
_OBSTACLE_RGBA = (0.55, 0.35, 0.3, 1.0)
#: terrain geoms meet contype 1 (bodies) and contype 2 (a board whose snow contacts are
#: explicit pairs with the floor, see models/snowboarder)
_CONAFFINITY = 3


def _flat(spec: mujoco.MjSpec, params: TomlTable, rng: np.random.Generator) -> None:
    """The scene's own floor, nothing added."""
    del spec, params, rng


def _uniform_xy(
    rng: np.random.Generator, area: tuple[float, float], n: int, center: tuple[float, float]
) -> np.ndarray:
    half = np.array(area) / 2.0
    return np.array(center) + rng.uniform(-half, half, size=(n, 2))


def _rough(spec: mujoco.MjSpec, params: TomlTable, rng: np.random.Generator) -> None:
    """Spheres buried in the floor so that a cap of each sticks out (random bumps)."""
    count = params.integer("bumps", 400, low=0)
    area = params.vector2("area", (3.0, 3.0), positive=True)
    center = params.vector2("center", (0.0, 0.0))
    radius = params.pair("radius", (0.03, 0.08))
    height = params.pair("height", (0.005, 0.02))
    xy = _uniform_xy(rng, area, count, center)
    radii = rng.uniform(*radius, size=count)
    heights = np.minimum(rng.uniform(*height, size=count), radii)
    for i in range(count):
        spec.worldbody.add_geom(
            name=f"bump{i}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[radii[i], 0.0, 0.0],
            pos=[xy[i, 0], xy[i, 1], heights[i] - radii[i]],
            rgba=_BUMP_RGBA,
            conaffinity=_CONAFFINITY,
        )


def _obstacles(spec: mujoco.MjSpec, params: TomlTable, rng: np.random.Generator) -> None:
    """Boxes and spheres lying on the floor, with a clear circle around the start."""
    boxes = params.integer("boxes", 25, low=0)
    spheres = params.integer("spheres", 15, low=0)
    area = params.vector2("area", (3.0, 3.0), positive=True)
    center = params.vector2("center", (0.0, 0.0))
    clear = params.number("clear_radius", 0.3, low=0.0)
    box_size = params.pair("box_size", (0.02, 0.06))
    box_height = params.pair("box_height", (0.01, 0.03))
    sphere_radius = params.pair("sphere_radius", (0.02, 0.05))
    sphere_height = params.pair("sphere_height", (0.01, 0.03))

    def place() -> np.ndarray:
        for _ in range(1000):
            xy = _uniform_xy(rng, area, 1, center)[0]
            if np.hypot(*xy) >= clear:
                return xy
        raise ConfigError("obstacles: clear_radius leaves no room in area; shrink clear_radius")

    for i in range(boxes):
        xy = place()
        half = rng.uniform(*box_size, size=2)
        half_z = rng.uniform(*box_height)
        yaw = rng.uniform(0.0, np.pi)
        spec.worldbody.add_geom(
            name=f"box{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[half[0], half[1], half_z],
            pos=[xy[0], xy[1], half_z],
            quat=[np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)],
            rgba=_OBSTACLE_RGBA,
            conaffinity=_CONAFFINITY,
        )
    for i in range(spheres):
        xy = place()
        r = rng.uniform(*sphere_radius)
        above = min(rng.uniform(*sphere_height), 2 * r)
        spec.worldbody.add_geom(
            name=f"rock{i}",
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[r, 0.0, 0.0],
            pos=[xy[0], xy[1], above - r],
            rgba=_OBSTACLE_RGBA,
            conaffinity=_CONAFFINITY,
        )


TERRAINS: dict[str, TerrainBuilder] = {
    "flat": _flat,
    "rough": _rough,
    "obstacles": _obstacles,
}


def terrain_names() -> list[str]:
    return list(TERRAINS)


def check_terrain(name: str) -> None:
    """Raise a ConfigError listing the valid names if ``name`` is not a terrain."""
    if name not in TERRAINS:
        raise ConfigError(f"unknown terrain {name!r}; valid terrains: {', '.join(TERRAINS)}")


def add_terrain(
    spec: mujoco.MjSpec,
    name: str,
    seed: int,
    settings: dict[str, Any],
    task_file: Path,
) -> None:
    """Add terrain ``name`` laid out from ``seed`` to ``spec``'s worldbody.

    Args:
        settings: the task's ``[terrain.<name>]`` table (may be empty: defaults apply).
        task_file: the task.toml, named in errors about its terrain keys.
    """
    check_terrain(name)
    table = TomlTable(task_file, f"terrain.{name}", settings)
    TERRAINS[name](spec, table, np.random.default_rng(seed))
    table.finish()
