"""Read an X3D file (as Blender's X3D exporter writes it) into named, placed objects.

Every ``Transform`` with a ``DEF`` name is an *object*, named after its DEF without
Blender's ``_TRANSFORM`` suffix (``DEF="L1_femur_TRANSFORM"`` is the object
``L1_femur``). Blender wraps each mesh in an inner ``<name>_ifs_TRANSFORM``; that one,
and Transforms without a DEF, only move what they hold. Shapes belong to the nearest
enclosing object. A shape is an X3D ``Box``, ``Cylinder`` or ``Sphere``, or a mesh
(``IndexedFaceSet``, ``IndexedTriangleSet``, ...) whose vertices make one of those
(Blender writes its Cube, Cylinder and UV Sphere as meshes). ``DEF``/``USE`` sharing
(Blender's linked duplicates) is followed.

Positions come out in the MuJoCo world: X3D is Y-up, so every transform is turned
by :data:`~sim2real.importers.geometry.X3D_TO_MUJOCO`. Metadata: the ``Metadata*``
nodes directly in an object's Transform, and those in a ``MetadataSet`` named
``sim2real`` there, become the object's fields (name -> text).
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim2real.config.user_file import read_user_bytes
from sim2real.errors import ConfigError
from sim2real.importers.geometry import Primitive, affine, fit_primitive, to_mujoco, x3d_transform

_GROUPS = {"Group", "StaticGroup", "Collision", "Anchor", "Billboard", "LOD", "Switch"}
_MESHES = {
    "IndexedFaceSet",
    "IndexedTriangleSet",
    "IndexedTriangleFanSet",
    "IndexedTriangleStripSet",
    "IndexedQuadSet",
    "TriangleSet",
    "TriangleFanSet",
    "TriangleStripSet",
    "QuadSet",
}
_METADATA = {
    "MetadataString",
    "MetadataDouble",
    "MetadataFloat",
    "MetadataInteger",
    "MetadataBoolean",
}
_NUMBER_SPLIT = re.compile(r"[\s,]+")
_MFSTRING = re.compile(r'"((?:[^"\\]|\\.)*)"')


@dataclass(frozen=True)
class X3DShape:
    """One shape of an object: its primitive, world transform (MuJoCo frame) and colour."""

    primitive: Primitive
    world: np.ndarray
    rgba: tuple[float, float, float, float] | None


@dataclass
class X3DObject:
    """A named Transform: where it is, what it holds, its metadata fields.

    Attributes:
        name: the object's name (DEF without ``_TRANSFORM``).
        world: 4x4 world transform in the MuJoCo frame (Z up) [m].
        enclosing: the name of the nearest enclosing object, None at the top.
        shapes: the shapes it holds (not those of objects inside it).
        fields: metadata, field name -> text.
    """

    name: str
    world: np.ndarray
    enclosing: str | None
    shapes: list[X3DShape] = field(default_factory=list)
    fields: dict[str, str] = field(default_factory=dict)


def _tag(element: ET.Element) -> str:
    return element.tag.rsplit("}", 1)[-1]


def object_name(def_name: str) -> str:
    """Blender's ``<name>_TRANSFORM`` DEF -> ``<name>``; any other DEF is the name."""
    return def_name.removesuffix("_TRANSFORM") or def_name


class _Reader:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.defs: dict[str, ET.Element] = {}
        self.objects: dict[str, X3DObject] = {}

    def fail(self, where: str, message: str) -> ConfigError:
        return ConfigError(f"{self.path}: {where}: {message}")

    def numbers(self, element: ET.Element, attr: str, default: list[float]) -> np.ndarray:
        text = element.get(attr)
        if text is None:
            return np.array(default, dtype=float)
        try:
            values = [float(v) for v in _NUMBER_SPLIT.split(text.strip()) if v]
        except ValueError:
            values = []
        if len(values) != len(default) and not (len(default) == 0 and values):
            raise self.fail(
                _tag(element), f'{attr}="{text}": expected {len(default) or "some"} numbers'
            )
        return np.array(values, dtype=float)

    def resolve(self, element: ET.Element) -> ET.Element:
        """Follow USE to the DEF'd node; register a DEF."""
        use = element.get("USE")
        if use is not None:
            if use not in self.defs:
                raise self.fail(
                    f'{_tag(element)} USE="{use}"', "no node with this DEF comes before it"
                )
            return self.defs[use]
        if element.get("DEF"):
            self.defs[element.get("DEF")] = element
        return element

    def walk(self, element: ET.Element, matrix: np.ndarray, enclosing: str | None) -> None:
        for child in element:
            child = self.resolve(child)
            tag = _tag(child)
            if tag == "Transform":
                local = x3d_transform(
                    self.numbers(child, "translation", [0, 0, 0]),
                    self.numbers(child, "rotation", [0, 0, 1, 0]),
                    self.numbers(child, "scale", [1, 1, 1]),
                    self.numbers(child, "center", [0, 0, 0]),
                    self.numbers(child, "scaleOrientation", [0, 0, 1, 0]),
                )
                world = matrix @ local
                inner = enclosing
                def_name = child.get("DEF")
                if def_name and not def_name.endswith("_ifs_TRANSFORM"):
                    inner = self.add_object(child, def_name, world, enclosing)
                self.walk(child, world, inner)
            elif tag in _GROUPS:
                self.walk(child, matrix, enclosing)
            elif tag == "Shape":
                self.add_shape(child, matrix, enclosing)

    def add_object(
        self, element: ET.Element, def_name: str, world: np.ndarray, enclosing: str | None
    ) -> str:
        name = object_name(def_name)
        if name in self.objects:
            raise self.fail(
                f'Transform DEF="{def_name}"',
                f"a second object named {name!r} (a USE of a whole object, or two DEFs); "
                "give every object its own name",
            )
        obj = X3DObject(name, to_mujoco(world), enclosing)
        obj.fields = self.metadata(element, name)
        self.objects[name] = obj
        return name

    def metadata(self, element: ET.Element, name: str) -> dict[str, str]:
        fields: dict[str, str] = {}
        nodes = []
        for child in element:
            child = self.resolve(child)
            if _tag(child) in _METADATA:
                nodes.append(child)
            elif _tag(child) == "MetadataSet" and child.get("name") == "sim2real":
                nodes.extend(self.resolve(n) for n in child if _tag(n) in _METADATA)
        for node in nodes:
            key = node.get("name")
            if not key:
                raise self.fail(f"object {name!r}", f"a {_tag(node)} without a name attribute")
            value = node.get("value", "")
            if _tag(node) == "MetadataString":
                quoted = _MFSTRING.findall(value)
                quoted = [re.sub(r"\\(.)", r"\1", q) for q in quoted]  # \" -> "
                value = " ".join(quoted) if quoted else value
            fields[key] = value.strip()
        return fields

    def add_shape(self, shape: ET.Element, matrix: np.ndarray, enclosing: str | None) -> None:
        if enclosing is None:
            raise self.fail(
                "Shape",
                "it is not inside any named Transform; put every shape in an object "
                "(a Transform with a DEF name, as Blender exports each object)",
            )
        rgba = None
        primitive = None
        for child in shape:
            child = self.resolve(child)
            tag = _tag(child)
            if tag == "Appearance":
                rgba = self.colour(child) or rgba
            elif tag == "Box":
                size = self.numbers(child, "size", [2, 2, 2])
                primitive = Primitive("box", np.zeros(3), size / 2.0)
            elif tag == "Cylinder":
                radius = self.numbers(child, "radius", [1])[0]
                height = self.numbers(child, "height", [2])[0]
                primitive = Primitive("cylinder", np.zeros(3), np.array([radius, height / 2, 0]))
            elif tag == "Sphere":
                radius = self.numbers(child, "radius", [1])[0]
                primitive = Primitive("sphere", np.zeros(3), np.array([radius, 0.0, 0.0]))
            elif tag in _MESHES:
                primitive = self.mesh_primitive(child, enclosing)
            elif tag not in _METADATA and tag != "MetadataSet":
                raise self.fail(
                    f"object {enclosing!r}",
                    f"a {tag} shape is not supported; build parts from boxes, cylinders and "
                    "spheres",
                )
        if primitive is not None:
            if np.any(primitive.half[: 3 if primitive.kind == "box" else 1] <= 0):
                raise self.fail(f"object {enclosing!r}", f"its {primitive.kind} has zero size")
            self.objects[enclosing].shapes.append(X3DShape(primitive, to_mujoco(matrix), rgba))

    def mesh_primitive(self, mesh: ET.Element, enclosing: str) -> Primitive:
        coords = [self.resolve(c) for c in mesh if _tag(c) in ("Coordinate", "CoordinateDouble")]
        if not coords:
            raise self.fail(f"object {enclosing!r}", f"its {_tag(mesh)} has no Coordinate")
        points = self.numbers(coords[0], "point", [])
        if len(points) % 3:
            raise self.fail(f"object {enclosing!r}", "Coordinate point needs x y z triples")
        primitive = fit_primitive(points.reshape(-1, 3))
        if primitive is None:
            raise self.fail(
                f"object {enclosing!r}",
                f"its mesh ({len(points) // 3} vertices) is not a box, cylinder or sphere. "
                "Build parts from Blender's Cube, Cylinder and UV Sphere and change them in "
                "Object Mode only (move, rotate, scale); Edit Mode changes make other shapes",
            )
        return primitive

    def colour(self, appearance: ET.Element) -> tuple[float, float, float, float] | None:
        for child in appearance:
            child = self.resolve(child)
            if _tag(child) == "Material":
                rgb = self.numbers(child, "diffuseColor", [0.8, 0.8, 0.8])
                alpha = 1.0 - self.numbers(child, "transparency", [0.0])[0]
                r, g, b = (float(np.clip(c, 0.0, 1.0)) for c in rgb)
                return (r, g, b, float(np.clip(alpha, 0.0, 1.0)))
        return None


def read_x3d(path: Path) -> dict[str, X3DObject]:
    """The named objects of an X3D file, in document order.

    Raises:
        ConfigError: the file is missing or malformed, or holds a shape that is not a
            box, cylinder or sphere; the message names the file and the object.
    """
    path = Path(path)
    data = read_user_bytes(path, "X3D file", "export one from Blender (sim2real.importers)")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ConfigError(f"{path}: malformed X3D (XML): {exc}") from exc
    if _tag(root) != "X3D":
        raise ConfigError(f"{path}: the root element is <{_tag(root)}>, not <X3D>")
    scene = next((c for c in root if _tag(c) == "Scene"), None)
    if scene is None:
        raise ConfigError(f"{path}: no <Scene> in the X3D file")
    reader = _Reader(path)
    reader.walk(scene, affine(), None)
    if not reader.objects:
        raise ConfigError(f"{path}: no named Transform (object) in the scene")
    return reader.objects
