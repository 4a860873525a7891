"""Blender's X3D export plus the objects' custom properties as X3D metadata.

Blender's X3D exporter (the "Web3D X3D/VRML2 format" add-on) writes each object as a
``Transform`` but drops custom properties, and the joint markers need theirs (type,
range, gains: see :mod:`sim2real.importers.markers`). This script runs that exporter
with the settings ``sim2real import-x3d`` expects, then writes each object's custom
properties into its Transform as a ``<MetadataSet name="sim2real">``: strings as
MetadataString, numbers as MetadataInteger / MetadataDouble, arrays as MetadataDouble,
booleans as MetadataBoolean. It is the paper's "customized X3D exporter", kept small.

Run it inside Blender (it needs only Blender's own Python and the X3D add-on enabled)::

    blender robot.blend --background --python blender_export.py -- robot.x3d

or open it in Blender's Text Editor and press Run Script (it writes ``<blend>.x3d``).
``python -c "import sim2real.importers.blender_export as m; print(m.__file__)"`` prints
where this file is. Nothing here imports sim2real, numpy or MuJoCo.
"""

from __future__ import annotations

import re
import sys
from xml.sax.saxutils import quoteattr

_DEF_UNSAFE = set(" \"'#,.[]\\{}")


def clean_def(name: str) -> str:
    """The DEF name Blender's X3D exporter gives an object (its ``clean_def``)."""
    if not name:
        name = "None"
    if name[0] in "1234567890+-":
        name = "_" + name
    return "".join("_" if c in _DEF_UNSAFE or ord(c) < 32 or ord(c) == 127 else c for c in name)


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


def add_metadata(x3d_text: str, properties: dict[str, dict[str, object]]) -> str:
    """Insert each object's properties into its ``<Transform DEF="<name>_TRANSFORM">``.

    Args:
        properties: Blender object name -> custom properties (objects without any are
            left out).

    Raises:
        KeyError: an object has no Transform in the file (not exported).
    """
    for name, props in properties.items():
        if not props:
            continue
        def_name = clean_def(name) + "_TRANSFORM"
        pattern = re.compile(r'([ \t]*)<Transform\s+DEF="' + re.escape(def_name) + r'"[^>]*?(/?)>')
        match = pattern.search(x3d_text)
        if match is None:
            raise KeyError(f"object {name!r}: no Transform DEF={def_name!r} in the export")
        indent = match.group(1) + "\t"
        block = metadata_set(props, indent)
        opening = match.group(0)
        if match.group(2):  # an empty, self-closed Transform
            opening = opening[:-2].rstrip() + ">"
            block += f"\n{match.group(1)}</Transform>"
        x3d_text = x3d_text[: match.start()] + opening + "\n" + block + x3d_text[match.end() :]
    return x3d_text


def export(filepath: str) -> None:  # pragma: no cover - runs inside Blender only
    """Export the open Blender scene to ``filepath`` with the objects' custom properties."""
    import bpy

    bpy.ops.export_scene.x3d(
        filepath=filepath,
        use_selection=False,
        use_hierarchy=True,
        use_mesh_modifiers=True,
        use_triangulate=False,
        name_decorations=True,
        axis_forward="Z",
        axis_up="Y",
        global_scale=1.0,
    )
    properties = {
        obj.name: {k: obj[k] for k in obj.keys() if not k.startswith("_")}  # noqa: SIM118
        for obj in bpy.context.scene.objects
    }
    with open(filepath, encoding="utf-8") as handle:
        text = handle.read()
    with open(filepath, "w", encoding="utf-8") as handle:
        handle.write(add_metadata(text, properties))
    print(f"sim2real: wrote {filepath} with the custom properties of {len(properties)} objects")


def main(argv: list[str]) -> None:  # pragma: no cover - runs inside Blender only
    """``blender file.blend --background --python blender_export.py -- out.x3d``."""
    import bpy

    args = argv[argv.index("--") + 1 :] if "--" in argv else []
    if args:
        out = args[0]
    elif bpy.data.filepath:
        out = bpy.data.filepath.rsplit(".", 1)[0] + ".x3d"
    else:
        raise SystemExit(
            "usage: blender FILE.blend --background --python blender_export.py -- OUT.x3d"
        )
    export(out)


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv)
