"""A joint marker's or part's metadata fields, read and checked; a marker's DOFs.

Errors name the file, the object and the field (:class:`Fields`); the fields
themselves are documented in :mod:`sim2real.importers.markers`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sim2real.errors import ConfigError
from sim2real.importers.x3d import X3DObject

JOINT_TYPES = {"hinge": 1, "universal": 2, "ball": 3, "fixed": 0}
DEFAULT_AXES = {"hinge": "z", "universal": "zy", "ball": "zyx", "fixed": ""}
MARKER_PREFIX = "joint_"
GAIN_FIELDS = ("kp", "kv", "force", "damping", "armature", "frictionloss")
MARKER_FIELDS = (
    "type",
    "parent",
    "child",
    "range",
    "actuated",
    "axes",
    "name",
    "dof_names",
    "home",
    *GAIN_FIELDS,
)
FIXED_FIELDS = ("type", "parent", "child", "name")
PART_FIELDS = ("density", "mass")


@dataclass(frozen=True)
class Dof:
    """One rotational degree of freedom: name, world axis, range [rad] or None, home [rad]."""

    name: str
    axis: np.ndarray
    range: tuple[float, float] | None
    home: float


class Fields:
    """One object's metadata being read; errors name the file, the object and the field."""

    def __init__(self, path: Path, kind: str, obj: X3DObject, known: tuple[str, ...]) -> None:
        self.path, self.kind, self.name, self.data = path, kind, obj.name, dict(obj.fields)
        unknown = sorted(set(self.data) - set(known))
        if unknown:
            raise self.error(
                ", ".join(unknown),
                f"unknown field(s); the fields of a {kind} are: " + ", ".join(known),
            )

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(f"{self.path}: {self.kind} {self.name!r}: {key}: {message}")

    def text(self, key: str) -> str | None:
        value = self.data.get(key)
        return value if value else None

    def numbers(self, key: str, counts: tuple[int, ...]) -> list[float] | None:
        text = self.text(key)
        if text is None:
            return None
        try:
            values = [float(v) for v in text.replace(",", " ").split()]
        except ValueError:
            values = []
        if len(values) not in counts or not all(math.isfinite(v) for v in values):
            want = " or ".join(str(c) for c in counts)
            raise self.error(key, f"expected {want} number(s), got {text!r}")
        return values

    def number(self, key: str, low: float = 0.0, positive: bool = False) -> float | None:
        values = self.numbers(key, (1,))
        if values is None:
            return None
        if values[0] < low or (positive and values[0] <= 0):
            raise self.error(key, f"{values[0]} must be {'> 0' if positive else f'>= {low}'}")
        return values[0]

    def boolean(self, key: str, default: bool) -> bool:
        text = self.text(key)
        if text is None:
            return default
        if text.lower() not in ("true", "false", "1", "0"):
            raise self.error(key, f"expected true or false, got {text!r}")
        return text.lower() in ("true", "1")


def parse_dofs(fields: Fields, kind: str, name: str, frame: np.ndarray) -> tuple[Dof, ...]:
    n = JOINT_TYPES[kind]
    axes = (fields.text("axes") or DEFAULT_AXES[kind]).replace(" ", "").lower()
    if len(axes) != n or set(axes) - set("xyz") or len(set(axes)) != n:
        raise fields.error("axes", f"a {kind} joint needs {n} distinct letters of x, y, z")
    names_text = fields.text("dof_names")
    names = names_text.split() if names_text else None
    if names is None:
        names = [name] if n == 1 else [f"{name}_{a}" for a in axes]
    elif len(names) != n:
        raise fields.error("dof_names", f"a {kind} joint needs {n} names, got {names_text!r}")
    actuated = fields.boolean("actuated", True)
    ranges = fields.numbers("range", (2, 2 * n))
    if ranges is None and actuated:
        raise fields.error(
            "range",
            "missing field: an actuated joint needs its limits [rad], e.g. '-0.5 0.5' "
            "(or set actuated = false for a free, unpowered joint)",
        )
    pairs: list[tuple[float, float] | None] = [None] * n
    if ranges is not None:
        pairs = (
            [(ranges[0], ranges[1])] * n
            if len(ranges) == 2
            else list(zip(ranges[0::2], ranges[1::2], strict=True))
        )
        for lo, hi in pairs:
            if not lo < hi:
                raise fields.error("range", f"low {lo} must be below high {hi}")
    homes = fields.numbers("home", (1, n)) or [0.0]
    homes = homes * n if len(homes) == 1 else homes
    dofs = []
    for i, letter in enumerate(axes):
        span = pairs[i]
        if span is not None and not span[0] <= homes[i] <= span[1]:
            raise fields.error(
                "home", f"{homes[i]} rad is outside the range {span} of {names[i]}; set home"
            )
        dofs.append(Dof(names[i], frame[:, "xyz".index(letter)], span, homes[i]))
    return tuple(dofs)
