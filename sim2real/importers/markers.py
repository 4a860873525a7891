"""Joint markers and parts -> a tree of bodies: the rules of the X3D model pipeline.

An X3D object (see :mod:`sim2real.importers.x3d`) is a **joint marker** when its name
starts with ``joint_`` or its metadata has a ``type`` field; the other objects with
shapes are **parts** (rigid pieces). A marker's centre is the joint's position and its
local axes are the rotation axes. Its fields:

=============  =========================================================================
``type``       required: ``hinge`` (1 DOF), ``universal`` (2), ``ball`` (3, as three
               hinges so each can be servo-driven) or ``fixed`` (welds child to parent)
``parent``     the part it hangs from; default: the part it is inside (in Blender, the
               marker's parent object)
``child``      the part it moves; default: the one part directly inside the marker
``range``      [rad] ``lo hi`` for every DOF, or ``lo1 hi1 lo2 hi2 ...`` one pair per DOF;
               required for an actuated joint
``actuated``   ``true`` (default) or ``false``: a position actuator ``<joint>_act`` per DOF
``axes``       the marker's local axes the DOFs turn about, in order: default ``z``
               (hinge), ``zy`` (universal: yaw then pitch), ``zyx`` (ball)
``name``       the joint's name; default: the marker's name without ``joint_``
``dof_names``  names of a universal or ball joint's DOFs; default ``<name>_<axis>``
``home``       [rad] the DOFs' angles in the ``home`` keyframe (default 0)
``kp`` ``kv``  position gain [N·m/rad] and damping gain [N·m·s/rad] of the actuators
``force``      the actuators' torque limit [N·m]
``damping`` ``armature`` ``frictionloss``  joint damping [N·m·s/rad], reflected rotor
               inertia [kg·m²], dry friction [N·m]; default: the servo class's for an
               actuated joint, 0 for a passive one (it has no servo)
=============  =========================================================================

A part's fields: ``density`` [kg/m³] or ``mass`` [kg] (shared among its shapes by
volume). A part inside another part (Blender parenting) and not the child of any marker
is welded to it. Exactly one body is the child of no marker: the root, which gets the
free joint.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim2real.errors import ConfigError
from sim2real.importers.geometry import PlacedGeom, axis_directions, place, rigid_frame
from sim2real.importers.marker_fields import (
    FIXED_FIELDS,
    GAIN_FIELDS,
    JOINT_TYPES,
    MARKER_FIELDS,
    MARKER_PREFIX,
    PART_FIELDS,
    Dof,
    Fields,
    parse_dofs,
)
from sim2real.importers.x3d import X3DObject

_DEF_UNSAFE = set(" \"'#,.[]\\{}")


@dataclass(frozen=True)
class Joint:
    """What one marker says: the bodies it connects and its degrees of freedom."""

    marker: str
    name: str
    type: str
    parent: str
    child: str
    pos: np.ndarray
    dofs: tuple[Dof, ...]
    actuated: bool
    gains: dict[str, float]
    given: tuple[str, ...] = ()  # which of "parent", "child" the marker's fields name

    def source(self, key: str) -> str:
        """Where the parent or child came from, for messages: its field or the hierarchy."""
        value = self.parent if key == "parent" else self.child
        if key in self.given:
            return f"{key} {value!r} (its {key} field)"
        where = "the part it is inside" if key == "parent" else "the part inside it"
        return f"{key} {value!r} ({where})"


@dataclass(frozen=True)
class Geom:
    """A geom of a body: the part it came from, its placement, colour and mass source."""

    part: str
    placed: PlacedGeom
    rgba: tuple[float, float, float, float] | None
    mass: float | None
    density: float


@dataclass
class Body:
    """A rigid body: its world frame (position [m], rotation), geoms, joint and children."""

    name: str
    pos: np.ndarray
    rot: np.ndarray
    geoms: list[Geom] = field(default_factory=list)
    joint: Joint | None = None
    children: list[Body] = field(default_factory=list)


def blender_def_name(name: str) -> str:
    """A Blender object name as its X3D exporter spells it (``L1.femur`` -> ``L1_femur``)."""
    if name and name[0] in "0123456789+-":
        name = "_" + name
    return "".join("_" if c in _DEF_UNSAFE or ord(c) < 32 or ord(c) == 127 else c for c in name)


def is_marker(obj: X3DObject) -> bool:
    """A joint marker: named ``joint_...`` or with a ``type`` field."""
    return obj.name.startswith(MARKER_PREFIX) or "type" in obj.fields


def _suggest(name: str, choices: list[str]) -> str:
    close = difflib.get_close_matches(name, choices, n=3)
    if close:
        return f"; did you mean {', '.join(repr(c) for c in close)}?"
    return f"; the parts are: {', '.join(choices)}" if len(choices) <= 12 else ""


class _Assembler:
    def __init__(self, path: Path, objects: dict[str, X3DObject]) -> None:
        self.path, self.objects = path, objects
        self.markers = [o for o in objects.values() if is_marker(o)]
        self.parts = {o.name: o for o in objects.values() if not is_marker(o) and o.shapes}

    def enclosing_part(self, name: str) -> str | None:
        """The nearest part above ``name`` in the X3D hierarchy (markers skipped)."""
        above = self.objects[name].enclosing
        while above is not None and above not in self.parts:
            above = self.objects[above].enclosing
        return above

    def check_part(self, fields: Fields, key: str, name: str) -> str:
        name = blender_def_name(name)
        if name in self.parts:
            return name
        if name in self.objects and is_marker(self.objects[name]):
            raise fields.error(key, f"{name!r} is a joint marker, not a part")
        raise fields.error(key, f"unknown body {name!r}" + _suggest(name, sorted(self.parts)))

    def marker_child(self, marker: X3DObject, fields: Fields) -> str:
        explicit = fields.text("child")
        if explicit:
            return self.check_part(fields, "child", explicit)
        inside = []
        for part in self.parts:
            above = self.objects[part].enclosing
            while (
                above is not None
                and above not in self.parts
                and not (is_marker(self.objects[above]))
            ):
                above = self.objects[above].enclosing
            if above == marker.name:
                inside.append(part)
        if len(inside) == 1:
            return inside[0]
        if not inside:
            raise fields.error(
                "child",
                "missing field: name the part this joint moves, or put that part inside "
                "the marker (in Blender: parent it to the marker)",
            )
        raise fields.error(
            "child",
            f"{len(inside)} parts are inside the marker ({', '.join(inside)}); "
            "name one with the child field, or parent the others to that one",
        )

    def marker_parent(self, marker: X3DObject, fields: Fields) -> str:
        explicit = fields.text("parent")
        if explicit:
            return self.check_part(fields, "parent", explicit)
        above = self.enclosing_part(marker.name)
        if above is None:
            raise fields.error(
                "parent",
                "missing field: name the part this joint hangs from, or put the marker inside "
                "that part (in Blender: parent the marker to it)",
            )
        return above

    def joint(self, marker: X3DObject) -> Joint:
        kind_fields = Fields(self.path, "joint marker", marker, MARKER_FIELDS)
        kind = kind_fields.text("type")
        if kind is None:
            raise kind_fields.error(
                "type",
                "missing field: set it to hinge, universal, ball or fixed (a custom "
                "property 'type' on the marker in Blender; see models/hexapod/README.md)",
            )
        kind = kind.lower()
        if kind not in JOINT_TYPES:
            raise kind_fields.error(
                "type", f"{kind!r} is not a joint type; use hinge, universal, ball or fixed"
            )
        fields = kind_fields
        if kind == "fixed":
            fields = Fields(self.path, "fixed joint marker", marker, FIXED_FIELDS)
        name = fields.text("name") or marker.name.removeprefix(MARKER_PREFIX)
        if not name:
            raise fields.error("name", "the joint has no name: call the marker joint_<name>")
        try:
            frame = axis_directions(marker.world)
        except ValueError as exc:
            raise fields.error("transform", f"{exc}; scale the marker evenly") from exc
        dofs = parse_dofs(fields, kind, name, frame) if kind != "fixed" else ()
        gains = {}
        for key in GAIN_FIELDS:
            value = fields.number(key, positive=key in ("kp", "force"))
            if value is not None:
                gains[key] = value
        return Joint(
            marker=marker.name,
            name=name,
            type=kind,
            parent=self.marker_parent(marker, fields),
            child=self.marker_child(marker, fields),
            pos=marker.world[:3, 3].copy(),
            dofs=dofs,
            actuated=fields.boolean("actuated", True) and kind != "fixed",
            gains=gains,
            given=tuple(k for k in ("parent", "child") if fields.text(k)),
        )

    def error(self, message: str) -> ConfigError:
        return ConfigError(f"{self.path}: {message}")

    def assemble(self, density: float) -> Body:
        if not self.parts:
            raise self.error("no parts: no named object holds a box, cylinder or sphere")
        joints = [self.joint(m) for m in self.markers]
        parent_of: dict[str, Joint] = {}
        for joint in joints:
            if joint.child in parent_of:
                other = parent_of[joint.child].marker
                raise self.error(
                    f"joint markers {other!r} and {joint.marker!r} both move part "
                    f"{joint.child!r} ({other!r}: {parent_of[joint.child].source('child')}; "
                    f"{joint.marker!r}: {joint.source('child')}): that closes a loop, and "
                    "MuJoCo's bodies form a tree; change the child field of one of them or "
                    "remove one"
                )
            parent_of[joint.child] = joint
        body_of: dict[str, str] = {}

        def body(part: str) -> str:
            if part not in body_of:
                above = None if part in parent_of else self.enclosing_part(part)
                body_of[part] = part if above is None else body(above)
            return body_of[part]

        for joint in joints:
            if body(joint.parent) == joint.child:
                raise self.error(
                    f"joint marker {joint.marker!r} connects part {joint.child!r} to itself: "
                    f"its {joint.source('parent')} is welded to its {joint.source('child')}; "
                    "name another part in the parent field"
                )
        self._check_cycles(parent_of, body)
        roots = [p for p in self.parts if body(p) == p and p not in parent_of]
        if len(roots) != 1:
            raise self.error(
                f"parts {', '.join(roots)} are connected to nothing: one root body is allowed. "
                "Connect each of the others with a joint marker (type fixed to weld it), or "
                "parent it to a part in Blender"
            )
        bodies = {p: self._body(p, parent_of.get(p)) for p in self.parts if body(p) == p}
        for part, obj in self.parts.items():
            bodies[body(part)].geoms.extend(self._geoms(obj, density))
        for joint in joints:  # in document order, so the output is stable
            child = bodies[joint.child]
            child.joint = joint
            bodies[body(joint.parent)].children.append(child)
        return bodies[roots[0]]

    def _check_cycles(self, parent_of: dict[str, Joint], body) -> None:
        for start in parent_of:
            path, current = [start], start
            while current in parent_of:
                current = body(parent_of[current].parent)
                if current == start:
                    joints = [parent_of[p] for p in path]
                    chain = " -> ".join([*reversed(path), path[-1]])
                    each = "; ".join(
                        f"{j.marker!r}: {j.source('parent')}, {j.source('child')}" for j in joints
                    )
                    raise self.error(
                        f"joint markers {', '.join(j.marker for j in joints)} form a cycle "
                        f"({chain}) through their parent and child fields ({each}): the "
                        "bodies must form a tree with one root; change the parent field of "
                        "one marker, or remove it"
                    )
                if current in path:
                    break  # a cycle that does not pass through start: found from its own start
                path.append(current)

    def _body(self, part: str, joint: Joint | None) -> Body:
        """The root's frame is its part's; a child's frame is its joint marker's."""
        source = self.parts[part] if joint is None else self.objects[joint.marker]
        pos, rot = rigid_frame(source.world)
        return Body(part, pos, rot)

    def _blame_scale(self, part: str, kind: str, exc: ValueError) -> None:
        """Raise the shear error naming the nearest object above ``part`` scaled unevenly."""
        name = self.objects[part].enclosing
        while name is not None:
            obj = self.objects[name]
            above = self.objects[obj.enclosing].world if obj.enclosing else np.eye(4)
            linear = np.linalg.solve(above, obj.world)[:3, :3]
            sigma = np.linalg.svd(linear, compute_uv=False)
            if np.ptp(sigma) > 1e-4 * sigma.max():
                scale = " ".join(f"{v:.4g}" for v in np.linalg.norm(linear, axis=0))
                raise self.error(
                    f"object {name!r}: its scale ({scale}) is not applied, and part {part!r} "
                    f"inside it is turned against it, which shears the {kind} of {part!r}; in "
                    f"Blender select {name!r} and apply its scale (Ctrl-A > Scale), then export "
                    "again"
                ) from exc
            name = obj.enclosing

    def _geoms(self, obj: X3DObject, density: float) -> list[Geom]:
        fields = Fields(self.path, "part", obj, PART_FIELDS)
        mass = fields.number("mass", positive=True)
        own_density = fields.number("density", positive=True)
        if mass is not None and own_density is not None:
            raise fields.error("mass", "give mass or density, not both")
        placed = []
        for shape in obj.shapes:
            try:
                placed.append((place(shape.primitive, shape.world), shape.rgba))
            except ValueError as exc:
                if "shears" in str(exc):
                    self._blame_scale(obj.name, shape.primitive.kind, exc)
                raise fields.error(
                    "shape",
                    f"{exc}; in Blender apply the scale (Ctrl-A > Scale) of every "
                    "object and export again",
                ) from exc
        total = sum(p.volume for p, _ in placed)
        return [
            Geom(
                part=obj.name,
                placed=p,
                rgba=rgba,
                mass=None if mass is None else mass * p.volume / total,
                density=own_density or density,
            )
            for p, rgba in placed
        ]


def assemble(path: Path, objects: dict[str, X3DObject], density: float = 1000.0) -> Body:
    """The body tree that ``objects`` describe, from the root body down.

    Args:
        density: [kg/m³] of parts that give neither ``density`` nor ``mass``.

    Raises:
        ConfigError: a marker lacks a field, names an unknown body, or the markers make a
            loop or a cycle; the message names the file and the marker or part.
    """
    return _Assembler(Path(path), objects).assemble(density)
