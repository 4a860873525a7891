"""Terrains, composed into a scene with MjSpec: flat, rough (buried bumps), obstacles,
slope (another incline) and rolling (a smooth random heightfield).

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


def _slope(spec: mujoco.MjSpec, params: TomlTable, rng: np.random.Generator) -> None:
    """Another incline: gravity tilted by an angle drawn from ``degrees``, downhill along +x.

    The floor stays a plane (the characters' contact pairs name it); only the direction
    of gravity changes, as in the riding scenes' own incline.
    """
    low, high = params.pair("degrees", (1.0, 6.0))
    if low < -45.0 or high > 45.0:
        raise ConfigError(f"{params.where('degrees')}: keep the incline within [-45, 45] degrees")
    angle = np.radians(rng.uniform(low, high))
    g = float(np.linalg.norm(spec.option.gravity)) or 9.81
    spec.option.gravity = [g * np.sin(angle), 0.0, -g * np.cos(angle)]


def _rolling(spec: mujoco.MjSpec, params: TomlTable, rng: np.random.Generator) -> None:
    """A smooth random heightfield: a sum of ``waves`` plane waves of random direction,
    wavelength in ``wavelength`` [m] and phase, scaled so that its peak-to-peak height is
    ``height`` [m], over ``area`` [m] around ``center``, resting on the floor. Within
    ``flat_start`` [m] of the origin (where characters start) it is flat, and it rises to
    its full height over the next ``flat_start`` metres.
    """
    area = params.vector2("area", (20.0, 20.0), positive=True)
    center = params.vector2("center", (0.0, 0.0))
    height = params.number("height", 0.1, positive=True)
    wavelength = params.pair("wavelength", (2.0, 8.0))
    waves = params.integer("waves", 6, low=1)
    resolution = params.number("resolution", 0.1, positive=True)
    flat_start = params.number("flat_start", 3.0, low=0.0)
    if wavelength[0] <= 0.0:
        raise ConfigError(f"{params.where('wavelength')}: wavelengths are > 0 m")
    ncol = max(2, round(area[0] / resolution) + 1)
    nrow = max(2, round(area[1] / resolution) + 1)
    x = np.linspace(-area[0] / 2, area[0] / 2, ncol)
    y = np.linspace(-area[1] / 2, area[1] / 2, nrow)
    xx, yy = np.meshgrid(x, y)
    z = np.zeros_like(xx)
    for _ in range(waves):
        direction = rng.uniform(0.0, 2.0 * np.pi)
        k = 2.0 * np.pi / rng.uniform(*wavelength)
        phase = rng.uniform(0.0, 2.0 * np.pi)
        z += np.sin(k * (np.cos(direction) * xx + np.sin(direction) * yy) + phase)
    z = (z - z.min()) / max(float(np.ptp(z)), 1e-12)
    if flat_start > 0.0:
        r = np.hypot(xx + center[0], yy + center[1])
        ramp = np.clip(r / flat_start - 1.0, 0.0, 1.0)
        z *= ramp * ramp * (3.0 - 2.0 * ramp)
    # rows run along y, columns along x; MuJoCo reads the elevation in [0, 1] times size[2]
    spec.add_hfield(
        name="rolling",
        size=[area[0] / 2, area[1] / 2, height, 0.05],
        nrow=nrow,
        ncol=ncol,
        userdata=z.ravel().tolist(),
    )
    spec.worldbody.add_geom(
        name="rolling",
        type=mujoco.mjtGeom.mjGEOM_HFIELD,
        hfieldname="rolling",
        pos=[center[0], center[1], 0.0],
        rgba=_BUMP_RGBA,
        conaffinity=_CONAFFINITY,
    )


TERRAINS: dict[str, TerrainBuilder] = {
    "flat": _flat,
    "rough": _rough,
    "obstacles": _obstacles,
    "slope": _slope,
    "rolling": _rolling,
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
