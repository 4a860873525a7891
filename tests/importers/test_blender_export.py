"""The Blender export script's writer, which runs without Blender: scene objects -> X3D."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim2real.importers import x3d_to_mjcf
from sim2real.importers.blender_export import (
    ExportError,
    SceneObject,
    clean_def,
    count_with_properties,
    transform_attributes,
    write_x3d,
)
from sim2real.importers.geometry import axis_angle_matrix, x3d_transform
from sim2real.importers.markers import blender_def_name
from sim2real.importers.x3d import read_x3d

CUBE = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
CUBE_FACES = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]


def _pose(axis, angle: float, translation, scale=(1.0, 1.0, 1.0)) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3] = axis_angle_matrix(np.array(axis, dtype=float), angle) @ np.diag(scale)
    matrix[:3, 3] = translation
    return matrix


def _box(name: str, parent: str | None, world: np.ndarray, half, **props) -> SceneObject:
    return SceneObject(
        name,
        parent,
        world,
        mesh=f"{name}_mesh",
        points=CUBE * np.array(half),
        faces=CUBE_FACES,
        rgba=(0.8, 0.4, 0.1, 1.0),
        properties=props,
    )


def _scene() -> list[SceneObject]:
    """A torso (box, turned), two hinge markers and two legs sharing one mesh."""
    torso = _box("torso", None, _pose([0, 0, 1], 0.3, [0.1, 0.2, 0.1]), [0.1, 0.05, 0.02])
    torso.properties = {"mass": 1.0}
    objects = [torso]
    for side, y in (("L", 0.05), ("R", -0.05)):
        marker = SceneObject(
            f"joint_{side}.hip",
            "torso",
            _pose([1, 0, 0], -1.2, [0.1, 0.2 + y, 0.1]),
            properties={"type": "hinge", "range": [-0.5, 0.5], "actuated": True, "kp": 3},
        )
        leg = _box(
            f"{side}.leg", marker.name, _pose([0, 1, 0], 0.4, [0.1, 0.2 + y, 0.05]), [1, 1, 1]
        )
        leg.points = CUBE * np.array([0.01, 0.01, 0.05])
        leg.mesh = "leg_mesh"  # a linked duplicate: one mesh, two objects
        objects += [marker, leg]
    return objects


def test_objects_land_where_blender_has_them(tmp_path: Path) -> None:
    path = tmp_path / "robot.x3d"
    objects = _scene()
    text = write_x3d(objects, path.name, "test")
    assert text.count('USE="ME_leg_mesh"') == 1  # the second leg shares the first's shape
    path.write_text(text)
    read = read_x3d(path)
    assert list(read) == ["torso", "joint_L_hip", "L_leg", "joint_R_hip", "R_leg"]
    for obj in objects:  # MuJoCo's world is Blender's
        assert np.allclose(read[clean_def(obj.name)].world, obj.world, atol=1e-7), obj.name
    assert read["R_leg"].enclosing == "joint_R_hip"
    shape = read["L_leg"].shapes[0]
    assert shape.primitive.kind == "box" and np.allclose(shape.primitive.half, [0.01, 0.01, 0.05])
    assert shape.rgba == (0.8, 0.4, 0.1, 1.0)
    assert read["torso"].fields == {"mass": "1.0"}
    assert read["joint_L_hip"].fields == {
        "type": "hinge",
        "range": "-0.5 0.5",
        "actuated": "true",
        "kp": "3",
    }
    xml, root = x3d_to_mjcf(path, "robot")
    assert root.name == "torso" and [c.name for c in root.children] == ["L_leg", "R_leg"]
    assert 'name="L_hip"' in xml and 'name="R_hip_act"' in xml


@pytest.mark.parametrize("seed", range(24))
def test_transform_fields_make_the_matrix_exactly(seed: int) -> None:
    rng = np.random.default_rng(seed)
    matrix = np.eye(4)
    matrix[:3, :3] = rng.normal(size=(3, 3))  # sheared, and mirrored for some seeds
    if seed == 0:
        matrix[:3, :3] = _pose([1, 2, 3], 2.0, [0, 0, 0], [1.0, 2.0, 0.5])[:3, :3]
    if seed == 1:
        matrix[:3, :3] = np.diag([-1.0, 1.0, 1.0]) @ axis_angle_matrix(np.array([0, 1, 0]), np.pi)
    matrix[:3, 3] = rng.normal(size=3)
    attrs = {k: np.array(v.split(), dtype=float) for k, v in transform_attributes(matrix).items()}
    assert ("scaleOrientation" in attrs) == (seed > 1)  # only a shear needs it
    rebuilt = x3d_transform(
        attrs["translation"],
        attrs["rotation"],
        attrs["scale"],
        np.zeros(3),
        attrs.get("scaleOrientation", np.array([0, 0, 1, 0.0])),
    )
    assert np.allclose(rebuilt, matrix, atol=1e-7)


def test_names_that_clean_to_one_def_are_refused() -> None:
    objects = [_box("leg.1", None, np.eye(4), [1, 1, 1]), _box("leg_1", None, np.eye(4), [1, 1, 1])]
    with pytest.raises(ExportError, match=r"'leg.1' and 'leg_1' are both written as 'leg_1'"):
        write_x3d(objects, "x.x3d", "test")


def test_zero_scale_names_the_object() -> None:
    flat = _box("flat", None, _pose([0, 0, 1], 0.0, [0, 0, 0], [1.0, 0.0, 1.0]), [1, 1, 1])
    with pytest.raises(ExportError, match=r"object 'flat': .*scaled to zero"):
        write_x3d([flat], "x.x3d", "test")


def test_property_types_become_metadata_types(tmp_path: Path) -> None:
    props = {"s": 'say "hi"', "i": 2, "f": 0.5, "b": False, "a": [1, 2.5], "_hidden": 1}
    path = tmp_path / "m.x3d"
    path.write_text(write_x3d([_box("part", None, np.eye(4), [1, 1, 1], **props)], "m", "t"))
    text = path.read_text()
    for node in ("MetadataString", "MetadataInteger", "MetadataDouble", "MetadataBoolean"):
        assert node in text
    assert "_hidden" not in text
    fields = read_x3d(path)["part"].fields
    assert fields == {"s": 'say "hi"', "i": "2", "f": "0.5", "b": "false", "a": "1.0 2.5"}


def test_only_objects_with_properties_are_counted() -> None:
    objects = _scene()  # torso and two markers have properties; the legs none
    objects.append(SceneObject("lamp", None, np.eye(4), properties={"_RNA_UI": {}}))
    assert count_with_properties(objects) == 3 and len(objects) == 6


@pytest.mark.parametrize("name", ["L1.femur", "left leg", "3rd", "a,b[c]", "plain"])
def test_names_are_cleaned_as_blender_does(name: str) -> None:
    assert clean_def(name) == blender_def_name(name)
    assert clean_def("L1.femur") == "L1_femur" and clean_def("3rd") == "_3rd"
