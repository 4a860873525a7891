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
headless and offline. Nothing here imports sim2real or MuJoCo, only numpy (which
Blender ships).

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

import sys
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

#: Blender (x, y, z) -> X3D (-x, z, y): the X3D add-on's default axis conversion
#: (Forward Z, Up Y); ``sim2real.importers.geometry.X3D_TO_MUJOCO`` is its inverse.
BLENDER_TO_X3D = np.array(
    [[-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
)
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
    world: np.ndarray
    mesh: str | None = None
    points: np.ndarray | None = None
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
    return " ".join(f"{float(v) + 0.0:.9g}" for v in np.ravel(values))


def _axis_angle(rot: np.ndarray) -> np.ndarray:
    """X3D SFRotation (x y z angle [rad]) of a 3x3 rotation matrix."""
    angle = float(np.arccos(np.clip((np.trace(rot) - 1.0) / 2.0, -1.0, 1.0)))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 1.0, 0.0])
    axis = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if np.linalg.norm(axis) < 1e-6:  # near pi: the axis from the symmetric part
        sym = (rot + np.eye(3)) / 2.0
        axis = sym[:, int(np.argmax(np.diag(sym)))]
    return np.array([*(axis / np.linalg.norm(axis)), angle])


def transform_attributes(matrix: np.ndarray) -> dict[str, str]:
    """The X3D Transform fields that make the 4x4 affine ``matrix`` exactly.

    ``translation``, ``rotation``, ``scale`` and, only when the matrix shears (a rotated
    child of an unevenly scaled parent), ``scaleOrientation``: X3D's
    T * R * SR * S * SR^-1 is the polar decomposition, so any matrix can be written.
    """
    linear = np.asarray(matrix, dtype=float)[:3, :3]
    scale = np.linalg.norm(linear, axis=0)
    if np.any(scale < 1e-12):
        raise ValueError("the object is scaled to zero along an axis")
    rot = linear / scale
    orientation = None
    if np.max(np.abs(rot.T @ rot - np.eye(3))) > 1e-9:  # sheared: polar decomposition
        u, sigma, vt = np.linalg.svd(linear)
        if np.linalg.det(vt) < 0:
            vt[2] *= -1.0
            u[:, 2] *= -1.0
        if np.linalg.det(u) < 0:  # a mirror: one negative scale
            u[:, 2] *= -1.0
            sigma[2] *= -1.0
        scale = sigma
        rot, orientation = u @ vt, vt.T
    elif np.linalg.det(rot) < 0:  # a mirror: one negative scale
        rot = rot @ np.diag([1.0, 1.0, -1.0])
        scale = scale * np.array([1.0, 1.0, -1.0])
    attrs = {
        "translation": _num(np.asarray(matrix, dtype=float)[:3, 3]),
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
        self.worlds = {obj.name: np.asarray(obj.world, dtype=float) for obj in objects}
        self.lines: list[str] = []

    def transform(self, obj: SceneObject, indent: str) -> None:
        if obj.parent is None:
            local = BLENDER_TO_X3D @ self.worlds[obj.name]
        else:
            local = np.linalg.solve(self.worlds[obj.parent], self.worlds[obj.name])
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
        points = " ".join(f"{float(v) + 0.0:.7g}" for v in np.ravel(obj.points))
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
            np.array(obj.matrix_world, dtype=float),
            properties=_properties(obj),
        )
        if obj.type in _MESH_TYPES:
            evaluated = obj.evaluated_get(depsgraph)
            mesh = evaluated.to_mesh()
            if mesh is not None and len(mesh.vertices):
                points = np.zeros(3 * len(mesh.vertices))
                mesh.vertices.foreach_get("co", points)
                item.points = points.reshape(-1, 3)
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
    with_properties = sum(1 for o in objects if any(not k.startswith("_") for k in o.properties))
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
