"""Build the example hexapod in Blender and export it: how models/hexapod/hexapod.x3d was made.

It builds what a person would build by hand in Blender: parts from the Cube, Cylinder
and UV Sphere primitives (their scale applied), joint markers (small cubes named
joint_<name>, local axes on the rotation axes) with custom properties, parented into
a hierarchy. Legs are linked duplicates (one mesh each for femur, tibia, foot). Then
it exports with sim2real's Blender export script (which writes the X3D itself: no
add-on needed). Run it with the ``blender`` binary or with the ``bpy`` module::

    blender --background --python make_hexapod.py -- hexapod.x3d
    python make_hexapod.py -- hexapod.x3d

(``hexapod.x3d`` in this folder was exported by Blender 4.2 with the X3D add-on and
the earlier script; tests/importers/test_blender_bpy.py re-exports this scene with
today's script and checks it imports to the same ``hexapod.xml``.)

Units: m, kg, rad. World: Blender's (Z up, the hexapod faces +X).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import bpy

HIP_Z = 0.09  # m: hip height, the middle of the torso
TORSO = (0.24, 0.14, 0.04)  # m: torso box, full extents
HIPS = {  # leg -> (hip x, hip y, splay angle from +x [rad])
    "L1": (0.09, 0.07, math.radians(45)),
    "L2": (0.0, 0.07, math.radians(90)),
    "L3": (-0.09, 0.07, math.radians(135)),
    "R1": (0.09, -0.07, math.radians(-45)),
    "R2": (0.0, -0.07, math.radians(-90)),
    "R3": (-0.09, -0.07, math.radians(-135)),
}
FEMUR = (0.009, 0.07)  # m: radius, length (horizontal, out from the hip)
TIBIA_OUT, TIBIA_DOWN, TIBIA_RADIUS = 0.025, 0.078, 0.008  # m: knee to foot centre
FOOT_RADIUS = 0.012  # m; HIP_Z - TIBIA_DOWN - FOOT_RADIUS = 0: the feet touch the floor
COLOURS = {  # material -> diffuse colour (the X3D Material's diffuseColor)
    "chassis": (0.3, 0.35, 0.45, 1.0),
    "femur": (0.85, 0.55, 0.2, 1.0),
    "tibia": (0.25, 0.25, 0.3, 1.0),
    "head": (0.8, 0.2, 0.2, 1.0),
    "marker": (0.9, 0.9, 0.1, 1.0),
}


def parent(child: bpy.types.Object, to: bpy.types.Object) -> None:
    """Blender's Ctrl-P (Object, keep transform)."""
    child.parent = to
    child.matrix_parent_inverse = to.matrix_world.inverted()


def add(
    kind: str, name: str, material: str, location, rotation=(0.0, 0.0, 0.0), **size
) -> bpy.types.Object:
    if kind == "cube":
        bpy.ops.mesh.primitive_cube_add(location=location, rotation=rotation, **size)
    elif kind == "cylinder":
        bpy.ops.mesh.primitive_cylinder_add(
            vertices=16, location=location, rotation=rotation, **size
        )
    else:
        bpy.ops.mesh.primitive_uv_sphere_add(
            segments=16, ring_count=8, location=location, rotation=rotation, **size
        )
    obj = bpy.context.object
    obj.name = name
    if material not in bpy.data.materials:
        bpy.data.materials.new(material).diffuse_color = COLOURS[material]
    obj.data.materials.append(bpy.data.materials[material])
    return obj


def linked_copy(source: bpy.types.Object, name: str, location, rotation) -> bpy.types.Object:
    """Blender's Alt-D: a new object sharing the source's mesh."""
    obj = source.copy()
    obj.name = name
    obj.location, obj.rotation_euler = location, rotation
    bpy.context.collection.objects.link(obj)
    return obj


def build() -> None:
    bpy.ops.wm.read_homefile(use_empty=True)  # an empty scene; preferences (add-ons) kept
    torso = add("cube", "torso", "chassis", (0.0, 0.0, HIP_Z), size=1.0)
    torso.scale = TORSO
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    torso["mass"] = 1.0  # kg: chassis, battery, electronics, the six hip-yaw servos
    head = add("sphere", "head", "head", (0.125, 0.0, HIP_Z + 0.01), radius=0.025)
    head["density"] = 500.0
    mount = add("cube", "joint_head_mount", "marker", (0.12, 0.0, HIP_Z + 0.01), size=0.01)
    mount["type"] = "fixed"
    parent(mount, torso)
    parent(head, mount)

    meshes: dict[str, bpy.types.Object] = {}
    tibia_length = math.hypot(TIBIA_OUT, TIBIA_DOWN)
    tibia_tilt = math.atan2(TIBIA_OUT, -TIBIA_DOWN)  # about y: +z towards the foot
    for leg, (x, y, angle) in HIPS.items():
        out = (math.cos(angle), math.sin(angle))
        hip = (x, y, HIP_Z)
        knee = (x + FEMUR[1] * out[0], y + FEMUR[1] * out[1], HIP_Z)
        foot = (knee[0] + TIBIA_OUT * out[0], knee[1] + TIBIA_OUT * out[1], HIP_Z - TIBIA_DOWN)

        hip_marker = add("cube", f"joint_{leg}_hip", "marker", hip, (0, 0, angle), size=0.015)
        hip_marker["type"] = "universal"  # yaw about local z, then pitch about local y
        hip_marker["dof_names"] = f"{leg}_yaw {leg}_pitch"
        hip_marker["range"] = [-0.5, 0.5, -0.6, 0.6]
        knee_marker = add(
            "cube", f"joint_{leg}_knee", "marker", knee, (-math.pi / 2, 0, angle), size=0.015
        )
        knee_marker["type"] = "hinge"  # about local z: horizontal, across the leg
        knee_marker["range"] = [-0.8, 0.8]

        femur_at = tuple((h + k) / 2 for h, k in zip(hip, knee, strict=True))
        tibia_at = tuple((k + f) / 2 for k, f in zip(knee, foot, strict=True))
        femur_rot, tibia_rot = (0.0, math.pi / 2, angle), (0.0, tibia_tilt, angle)
        if not meshes:
            radius, length = FEMUR
            femur = add(
                "cylinder",
                f"{leg}_femur",
                "femur",
                femur_at,
                femur_rot,
                radius=radius,
                depth=length,
            )
            tibia = add(
                "cylinder",
                f"{leg}_tibia",
                "tibia",
                tibia_at,
                tibia_rot,
                radius=TIBIA_RADIUS,
                depth=tibia_length,
            )
            foot_obj = add("sphere", f"{leg}_foot", "tibia", foot, radius=FOOT_RADIUS)
            meshes = {"femur": femur, "tibia": tibia, "foot": foot_obj}
        else:
            femur = linked_copy(meshes["femur"], f"{leg}_femur", femur_at, femur_rot)
            tibia = linked_copy(meshes["tibia"], f"{leg}_tibia", tibia_at, tibia_rot)
            foot_obj = linked_copy(meshes["foot"], f"{leg}_foot", foot, (0.0, 0.0, 0.0))
        femur["mass"] = 0.075  # kg: the knee servo (57 g) and its bracket
        tibia["density"] = 1240.0  # kg/m^3: PLA
        foot_obj["density"] = 1240.0
        bpy.context.view_layer.update()
        parent(hip_marker, torso)
        parent(femur, hip_marker)
        parent(knee_marker, femur)
        parent(tibia, knee_marker)
        parent(foot_obj, tibia)  # welded to the tibia: no marker between them
    bpy.context.view_layer.update()


def main() -> None:
    argv = sys.argv[sys.argv.index("--") + 1 :] if "--" in sys.argv else []
    out = Path(argv[0] if argv else "hexapod.x3d").resolve()
    build()
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "sim2real" / "importers"))
    import blender_export

    blender_export.export(str(out))


if __name__ == "__main__":
    main()
