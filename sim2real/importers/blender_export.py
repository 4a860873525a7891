"""Blender scene -> the X3D file ``sim2real import-x3d`` reads, written from Blender's data.

Blender 4.2 and later ship no X3D exporter (the add-on became an extension, and no
``bpy`` wheel has it), so this script writes the X3D itself and needs no add-on: each
object becomes a ``<Transform DEF="<name>_TRANSFORM">`` (its transform relative to its
parent, exact: a ``scaleOrientation`` carries what rotation and scale alone cannot);
each mesh (curves, text and metaballs as their meshes, modifiers applied) an
``IndexedFaceSet`` of its vertices with its first material's viewport colour, shared
with ``DEF``/``USE`` by linked duplicates; each object's custom properties a
``<MetadataSet name="sim2real">`` (strings as MetadataString, integers as
MetadataInteger, numbers and number arrays as MetadataDouble, booleans as
MetadataBoolean). The root objects carry Blender's axis conversion to X3D's Y up
(Forward Z, Up Y, as the X3D add-on's defaults): ``sim2real import-x3d`` turns it back,
so MuJoCo's world is Blender's. Every object of the view layer is written, hidden ones
too (markers are often hidden while modelling); exclude a collection to leave it out.
It is the paper's "customized X3D exporter", kept small; it runs on Blender 3.6 to 5.x,
headless and offline. Nothing here imports sim2real, numpy or MuJoCo: it runs in any
Blender's Python.

From the ``blender`` binary::

    blender robot.blend --background --python blender_export.py -- robot.x3d

(or open this file in Blender's Text Editor and press Run Script: it writes
``<blend>.x3d``). From Python with the ``bpy`` module (``pip install bpy``)::

    python blender_export.py robot.blend robot.x3d

or, in a script that builds or opens the scene,
``from sim2real.importers.blender_export import export; export("robot.x3d")``.
``python -c "import sim2real.importers.blender_export as m; print(m.__file__)"`` prints
where this file is.
"""

from __future__ import annotations

import math
import sys
from array import array
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

Matrix = list[list[float]]

#: Blender (x, y, z) -> X3D (-x, z, y): the X3D add-on's default axis conversion
#: (Forward Z, Up Y); ``sim2real.importers.geometry.X3D_TO_MUJOCO`` is its inverse.
BLENDER_TO_X3D = [[-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0, 0, 0, 1.0]]
_DEF_UNSAFE = set(" \"'#,.[]\\{}")
_MESH_TYPES = {"MESH", "CURVE", "SURFACE", "FONT", "META"}


class ExportError(RuntimeError):
    """The scene cannot be written as sim2real's X3D; the message names the object."""


@dataclass
class SceneObject:
    """What the X3D file needs of one Blender object.

    Attributes:
        name: the Blender object name.
        parent: the name of the nearest exported ancestor, None at the top.
        world: 4x4 world matrix (Blender's frame: Z up) [m].
        mesh: a key shared by objects with the same mesh and material (linked
            duplicates), or None when the object has no shape.
        points: (n, 3) vertex positions in the object's own frame [m].
        faces: each polygon's vertex indices.
        rgba: the first material's viewport colour, or None.
        properties: the custom properties (name -> value).
    """

    name: str
    parent: str | None
    world: Sequence[Sequence[float]]
    mesh: str | None = None
    points: Sequence[Sequence[float]] | None = None
    faces: list[list[int]] = field(default_factory=list)
    rgba: tuple[float, ...] | None = None
    properties: dict[str, object] = field(default_factory=dict)


def clean_def(name: str) -> str:
    """The DEF name Blender's X3D exporter gives an object (its ``clean_def``)."""
    if not name:
        name = "None"
    if name[0] in "1234567890+-":
        name = "_" + name
    return "".join("_" if c in _DEF_UNSAFE or ord(c) < 32 or ord(c) == 127 else c for c in name)


def _num(values) -> str:
    return " ".join(f"{float(v) + 0.0:.9g}" for v in values)


# 3x3 and 4x4 matrix arithmetic in plain Python (lists of rows): Blender's Python may
# lack numpy (Debian's blender package does without python3-numpy).
def _matrix(rows, n: int) -> Matrix:
    return [[float(rows[i][j]) for j in range(n)] for i in range(n)]


def _mul(a: Matrix, b: Matrix) -> Matrix:
    return [
        [sum(a[i][k] * b[k][j] for k in range(len(b))) for j in range(len(b[0]))]
        for i in range(len(a))
    ]


def _t(a: Matrix) -> Matrix:
    return [list(col) for col in zip(*a, strict=True)]


def _det(a: Matrix) -> float:
    return (
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
        - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
        + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    )


def _inv3(a: Matrix) -> Matrix:
    det = _det(a)
    cof = [
        [
            a[(j + 1) % 3][(i + 1) % 3] * a[(j + 2) % 3][(i + 2) % 3]
            - a[(j + 1) % 3][(i + 2) % 3] * a[(j + 2) % 3][(i + 1) % 3]
            for j in range(3)
        ]
        for i in range(3)
    ]
    return [[c / det for c in row] for row in cof]


def _relative(parent: Matrix, child: Matrix) -> Matrix:
    """parent^-1 @ child for 4x4 affine matrices."""
    inv = _inv3([row[:3] for row in parent[:3]])
    shift = [-sum(inv[i][k] * parent[k][3] for k in range(3)) for i in range(3)]
    inverse = [[*inv[i], shift[i]] for i in range(3)] + [[0.0, 0.0, 0.0, 1.0]]
    return _mul(inverse, child)


def _axis_angle(rot: Matrix) -> list[float]:
    """X3D SFRotation (x y z angle [rad]) of a 3x3 rotation matrix."""
    trace = rot[0][0] + rot[1][1] + rot[2][2]
    angle = math.acos(max(-1.0, min(1.0, (trace - 1.0) / 2.0)))
    if angle < 1e-12:
        return [0.0, 0.0, 1.0, 0.0]
    axis = [rot[2][1] - rot[1][2], rot[0][2] - rot[2][0], rot[1][0] - rot[0][1]]
    if math.hypot(*axis) < 1e-6:  # near pi: the axis from the symmetric part (R + I) / 2
        i = max(range(3), key=lambda k: rot[k][k])
        axis = [(rot[j][i] + (1.0 if j == i else 0.0)) / 2.0 for j in range(3)]
    norm = math.hypot(*axis)
    return [*(v / norm for v in axis), angle]


def _polar(linear: Matrix) -> tuple[Matrix, list[float], Matrix]:
    """linear = R @ V @ diag(s) @ V^T: rotation R, scales s, rotation V (det +1 each)."""
    sign = -1.0 if _det(linear) < 0 else 1.0  # a mirror: all three scales negative
    q = [[sign * v for v in row] for row in linear]
    for _ in range(100):  # Newton's iteration for the polar factor: q <- (q + q^-T) / 2
        inv_t = _t(_inv3(q))
        new = [[(q[i][j] + inv_t[i][j]) / 2.0 for j in range(3)] for i in range(3)]
        done = max(abs(new[i][j] - q[i][j]) for i in range(3) for j in range(3)) < 1e-15
        q = new
        if done:
            break
    p = _mul(_t(q), [[sign * v for v in row] for row in linear])  # symmetric positive
    p = [[(p[i][j] + p[j][i]) / 2.0 for j in range(3)] for i in range(3)]
    v = [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    for _ in range(50):  # cyclic Jacobi: p = v diag v^T
        off = max(abs(p[0][1]), abs(p[0][2]), abs(p[1][2]))
        if off < 1e-15 * max(abs(p[i][i]) for i in range(3)):
            break
        for i, j in ((0, 1), (0, 2), (1, 2)):
            if p[i][j] == 0.0:
                continue
            theta = 0.5 * math.atan2(2.0 * p[i][j], p[j][j] - p[i][i])
            c, s = math.cos(theta), math.sin(theta)
            g = [[1.0 if a == b else 0.0 for b in range(3)] for a in range(3)]
            g[i][i], g[j][j], g[i][j], g[j][i] = c, c, s, -s
            p, v = _mul(_mul(_t(g), p), g), _mul(v, g)
    if _det(v) < 0:
        v = [[row[0], row[1], -row[2]] for row in v]
    return q, [sign * p[i][i] for i in range(3)], v


def transform_attributes(matrix: Sequence[Sequence[float]]) -> dict[str, str]:
    """The X3D Transform fields that make the 4x4 affine ``matrix`` exactly.

    ``translation``, ``rotation``, ``scale`` and, only when the matrix shears (a rotated
    child of an unevenly scaled parent), ``scaleOrientation``: X3D's
    T * R * SR * S * SR^-1 is the polar decomposition, so any matrix can be written.

    Raises:
        ValueError: the matrix scales an axis to zero.
    """
    m = _matrix(matrix, 4)
    linear = [row[:3] for row in m[:3]]
    scale = [math.sqrt(sum(linear[i][j] ** 2 for i in range(3))) for j in range(3)]
    if min(scale) < 1e-12 or abs(_det(linear)) < 1e-12 * max(scale) ** 3:
        raise ValueError("the object is scaled to zero along an axis")
    rot = [[linear[i][j] / scale[j] for j in range(3)] for i in range(3)]
    gram = _mul(_t(rot), rot)
    orientation = None
    if max(abs(gram[i][j] - (i == j)) for i in range(3) for j in range(3)) > 1e-9:
        rot, scale, orientation = _polar(linear)  # sheared
    elif _det(rot) < 0:  # a mirror: one negative scale
        rot = [[row[0], row[1], -row[2]] for row in rot]
        scale = [scale[0], scale[1], -scale[2]]
    attrs = {
        "translation": _num(m[i][3] for i in range(3)),
        "rotation": _num(_axis_angle(rot)),
        "scale": _num(scale),
    }
    if orientation is not None:
        attrs["scaleOrientation"] = _num(_axis_angle(orientation))
    return attrs


def _metadata_node(key: str, value: object) -> str:
    if hasattr(value, "to_list"):  # Blender's IDPropertyArray
        value = value.to_list()
    if isinstance(value, bool):
        return f'<MetadataBoolean name={quoteattr(key)} value="{str(value).lower()}" />'
    if isinstance(value, int):
        return f'<MetadataInteger name={quoteattr(key)} value="{value}" />'
    if isinstance(value, float):
        return f'<MetadataDouble name={quoteattr(key)} value="{value!r}" />'
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
        numbers = " ".join(repr(float(v)) for v in value)
        return f'<MetadataDouble name={quoteattr(key)} value="{numbers}" />'
    text = str(value).replace("\\", "\\\\").replace('"', '\\"')
    return f"<MetadataString name={quoteattr(key)} value={quoteattr(chr(34) + text + chr(34))} />"


def metadata_set(properties: dict[str, object], indent: str) -> str:
    """The ``MetadataSet name="sim2real"`` element holding ``properties``."""
    inner = indent + "\t"
    lines = [f'{indent}<MetadataSet containerField="metadata" name="sim2real">']
    for key, value in properties.items():
        node = _metadata_node(key, value).replace(" name=", ' containerField="value" name=', 1)
        lines.append(inner + node)
    lines.append(f"{indent}</MetadataSet>")
    return "\n".join(lines)


class _Writer:
    def __init__(self, objects: list[SceneObject]) -> None:
        self.objects = objects
        self.children: dict[str | None, list[SceneObject]] = {}
        self.mesh_defs: dict[str, str] = {}
        defs: dict[str, str] = {}
        for obj in objects:
            def_name = clean_def(obj.name)
            if def_name in defs:
                raise ExportError(
                    f"objects {defs[def_name]!r} and {obj.name!r} are both written as "
                    f"{def_name!r} (X3D names replace ' .,#[]{{}}' with '_'); rename one"
                )
            defs[def_name] = obj.name
            self.children.setdefault(obj.parent, []).append(obj)
        self.worlds = {obj.name: _matrix(obj.world, 4) for obj in objects}
        self.lines: list[str] = []

    def transform(self, obj: SceneObject, indent: str) -> None:
        if obj.parent is None:
            local = _mul(BLENDER_TO_X3D, self.worlds[obj.name])
        else:
            local = _relative(self.worlds[obj.parent], self.worlds[obj.name])
        try:
            attrs = transform_attributes(local)
        except ValueError as exc:
            raise ExportError(f"object {obj.name!r}: {exc}; give it a non-zero scale") from exc
        fields = "".join(f" {k}={quoteattr(v)}" for k, v in attrs.items())
        def_name = quoteattr(clean_def(obj.name) + "_TRANSFORM")
        self.lines.append(f"{indent}<Transform DEF={def_name}{fields}>")
        inner = indent + "\t"
        properties = {k: v for k, v in obj.properties.items() if not k.startswith("_")}
        if properties:
            self.lines.append(metadata_set(properties, inner))
        if obj.mesh is not None and obj.points is not None and len(obj.points):
            self.shape(obj, inner)
        for child in self.children.get(obj.name, []):
            self.transform(child, inner)
        self.lines.append(f"{indent}</Transform>")

    def shape(self, obj: SceneObject, indent: str) -> None:
        if obj.mesh in self.mesh_defs:
            self.lines.append(f"{indent}<Shape USE={quoteattr(self.mesh_defs[obj.mesh])} />")
            return
        def_name = "ME_" + clean_def(obj.mesh)
        while def_name in self.mesh_defs.values():
            def_name += "_"
        self.mesh_defs[obj.mesh] = def_name
        inner = indent + "\t"
        self.lines.append(f"{indent}<Shape DEF={quoteattr(def_name)}>")
        if obj.rgba is not None:
            rgb = _num([round(float(c), 6) for c in obj.rgba[:3]])
            alpha = float(obj.rgba[3]) if len(obj.rgba) > 3 else 1.0
            self.lines.append(
                f'{inner}<Appearance><Material diffuseColor="{rgb}" '
                f'transparency="{_num([round(1.0 - alpha, 6)])}" /></Appearance>'
            )
        index = " ".join(" ".join(str(i) for i in face) + " -1" for face in obj.faces)
        points = " ".join(f"{float(v) + 0.0:.7g}" for point in obj.points for v in point)
        self.lines.append(f'{inner}<IndexedFaceSet solid="false" coordIndex="{index}">')
        self.lines.append(f'{inner}\t<Coordinate point="{points}" />')
        self.lines.append(f"{inner}</IndexedFaceSet>")
        self.lines.append(f"{indent}</Shape>")


def write_x3d(objects: list[SceneObject], filename: str, generator: str) -> str:
    """The X3D text of ``objects`` (parents before or after children: any order).

    Raises:
        ExportError: two object names clean to one DEF name, or an object has zero scale.
    """
    writer = _Writer(objects)
    writer.lines += [
        '<?xml version="1.0" encoding="UTF-8"?>',
        '<X3D version="3.3" profile="Interchange">',
        "\t<head>",
        f'\t\t<meta name="filename" content={quoteattr(filename)} />',
        f'\t\t<meta name="generator" content={quoteattr(generator)} />',
        "\t</head>",
        "\t<Scene>",
    ]
    for obj in writer.children.get(None, []):
        writer.transform(obj, "\t\t")
    writer.lines += ["\t</Scene>", "</X3D>", ""]
    return "\n".join(writer.lines)


def count_with_properties(objects: list[SceneObject]) -> int:
    """How many of ``objects`` have custom properties to write (``_``-names are not)."""
    return sum(1 for obj in objects if any(not k.startswith("_") for k in obj.properties))


def _properties(obj) -> dict[str, object]:  # pragma: no cover - needs bpy
    values = {}
    for key in obj.keys():  # noqa: SIM118 - an ID's custom properties
        value = obj[key]
        if not key.startswith("_") and not hasattr(value, "keys"):  # groups are not fields
            values[key] = value
    return values


def scene_objects(context) -> list[SceneObject]:  # pragma: no cover - needs bpy
    """The objects of ``context``'s view layer as :class:`SceneObject` (reads bpy data)."""
    view_layer = context.view_layer
    depsgraph = context.evaluated_depsgraph_get()
    exported = list(view_layer.objects)
    names = {obj.name for obj in exported}
    out = []
    for obj in exported:
        parent = obj.parent
        while parent is not None and parent.name not in names:
            parent = parent.parent
        item = SceneObject(
            obj.name,
            parent.name if parent else None,
            _matrix(obj.matrix_world, 4),
            properties=_properties(obj),
        )
        if obj.type in _MESH_TYPES:
            evaluated = obj.evaluated_get(depsgraph)
            mesh = evaluated.to_mesh()
            if mesh is not None and len(mesh.vertices):
                points = array("d", bytes(8 * 3 * len(mesh.vertices)))
                mesh.vertices.foreach_get("co", points)
                item.points = [points[i : i + 3] for i in range(0, len(points), 3)]
                item.faces = [list(p.vertices) for p in mesh.polygons]
                material = next((s.material for s in obj.material_slots if s.material), None)
                item.rgba = tuple(material.diffuse_color) if material else None
                shared = obj.type == "MESH" and not obj.modifiers and not obj.data.shape_keys
                key = obj.data.name_full if shared else f"{obj.name}.mesh"
                item.mesh = f"{key}.{material.name}" if material else key
            evaluated.to_mesh_clear()
        out.append(item)
    return out


def export(filepath: str | Path, context=None) -> tuple[int, int]:  # pragma: no cover - bpy
    """Write the open Blender scene to ``filepath`` as sim2real's X3D.

    Args:
        context: a Blender context; default ``bpy.context``.

    Returns:
        The number of objects written and of those with custom properties.
    """
    import bpy

    context = context or bpy.context
    objects = scene_objects(context)
    filepath = Path(filepath)
    generator = f"Blender {bpy.app.version_string} (sim2real blender_export.py)"
    filepath.write_text(write_x3d(objects, filepath.name, generator), encoding="utf-8")
    with_properties = count_with_properties(objects)
    print(
        f"sim2real: wrote {filepath}: {len(objects)} objects, "
        f"the custom properties of {with_properties}"
    )
    return len(objects), with_properties


def main(argv: list[str]) -> None:  # pragma: no cover - needs bpy
    """``blender FILE.blend --background --python blender_export.py -- OUT.x3d`` or
    ``python blender_export.py FILE.blend OUT.x3d`` (the ``bpy`` module)."""
    import bpy

    if Path(argv[0]).name == Path(__file__).name:  # python blender_export.py ...
        if len(argv) != 3:
            raise SystemExit("usage: python blender_export.py FILE.blend OUT.x3d")
        bpy.ops.wm.open_mainfile(filepath=str(Path(argv[1]).resolve()))
        out = argv[2]
    elif "--" in argv and argv[argv.index("--") + 1 :]:
        out = argv[argv.index("--") + 1]
    elif bpy.data.filepath:
        out = bpy.data.filepath.rsplit(".", 1)[0] + ".x3d"
    else:
        raise SystemExit(
            "usage: blender FILE.blend --background --python blender_export.py -- OUT.x3d"
        )
    try:
        export(out)
    except ExportError as exc:
        raise SystemExit(f"sim2real: {exc}") from None


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv)
