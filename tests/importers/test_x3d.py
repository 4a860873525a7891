"""Reading X3D: Y-up to Z-up, primitives and Blender's meshes, DEF/USE, bad files."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from conftest import body, meta, two_legs

from sim2real.errors import ConfigError
from sim2real.importers import x3d_to_mjcf
from sim2real.importers.geometry import X3D_TO_MUJOCO, fit_primitive
from sim2real.importers.x3d import read_x3d


def _model(path: Path) -> mujoco.MjModel:
    xml, _ = x3d_to_mjcf(path, "robot")
    return mujoco.MjModel.from_xml_string(xml)


def test_y_up_becomes_z_up_as_blender_exports_it() -> None:
    # Blender's exporter (Forward Z, Up Y) writes Blender (x, y, z) as X3D (-x, z, y)
    blender = np.array([0.3, 0.2, 0.1])
    x3d = np.array([-0.3, 0.1, 0.2])
    assert np.allclose(X3D_TO_MUJOCO @ x3d, blender)
    assert np.isclose(np.linalg.det(X3D_TO_MUJOCO), 1.0)


def test_shapes_land_where_the_x3d_puts_them(write_x3d) -> None:
    objects = read_x3d(write_x3d(two_legs()))
    assert list(objects) == ["body", "joint_left_hip", "left_leg", "joint_right_hip", "right_leg"]
    assert np.allclose(objects["body"].world[:3, 3], [0, 0, 0.1])  # X3D y = 0.1 is up
    assert np.allclose(objects["joint_left_hip"].world[:3, 3], [0, 0.05, 0.1])  # X3D z -> y
    assert np.allclose(objects["left_leg"].world[:3, 3], [0, 0.05, 0.05], atol=1e-6)
    assert objects["left_leg"].shapes[0].rgba == (0.8, 0.4, 0.1, 1.0)


def test_box_and_cylinder_sizes_and_axes(write_x3d) -> None:
    model = _model(write_x3d(two_legs()))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    box = model.geom("body")
    assert box.type == mujoco.mjtGeom.mjGEOM_BOX
    # X3D Box size (x y z) = (0.2, 0.04, 0.1) full: MuJoCo half sizes (0.1, 0.05, 0.02)
    world_half = np.abs(data.geom_xmat[box.id].reshape(3, 3)) @ box.size
    assert np.allclose(world_half, [0.1, 0.05, 0.02])
    leg = model.geom("left_leg")
    assert leg.type == mujoco.mjtGeom.mjGEOM_CYLINDER
    assert np.allclose(leg.size[:2], [0.01, 0.05])
    # an X3D Cylinder stands along its y axis: up; MuJoCo's cylinder axis is its z
    assert np.allclose(np.abs(data.geom_xmat[leg.id].reshape(3, 3)[:, 2]), [0, 0, 1], atol=1e-6)


def test_mass_from_density_or_given_mass(write_x3d) -> None:
    model = _model(
        write_x3d(
            body(
                "".join(
                    [
                        '<Transform DEF="joint_j_TRANSFORM">',
                        meta(type="hinge", range="-1 1", child="leg"),
                        "</Transform>",
                        '<Transform DEF="leg_TRANSFORM" translation="0 -0.05 0">',
                        meta(density="500"),
                        '<Shape><Sphere radius="0.02"/></Shape></Transform>',
                    ]
                ),
                {"mass": "0.5"},
            )
        )
    )
    assert np.isclose(model.body("body").mass[0], 0.5)
    assert np.isclose(model.body("leg").mass[0], 500 * 4 / 3 * np.pi * 0.02**3)


def _box_mesh(half=(0.1, 0.05, 0.02)) -> np.ndarray:
    return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half


def _cylinder_mesh(radius=0.01, half=0.04, n=32) -> np.ndarray:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    ring = np.column_stack([radius * np.cos(a), radius * np.sin(a)])
    return np.vstack([np.column_stack([ring, np.full(n, z)]) for z in (-half, half)])


def _sphere_mesh(radius=0.03) -> np.ndarray:
    points = []
    for theta in np.linspace(0, np.pi, 9):
        for phi in np.linspace(0, 2 * np.pi, 16, endpoint=False):
            points.append(
                radius
                * np.array(
                    [np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)]
                )
            )
    return np.array(points)


def test_blender_meshes_are_recognized_as_primitives() -> None:
    box = fit_primitive(_box_mesh() + np.array([0.01, 0, 0]))
    assert box.kind == "box" and np.allclose(box.half, [0.1, 0.05, 0.02])
    assert np.allclose(box.center, [0.01, 0, 0])
    cylinder = fit_primitive(_cylinder_mesh())
    assert cylinder.kind == "cylinder" and cylinder.axis == 2
    assert np.allclose(cylinder.half[:2], [0.01, 0.04])
    sphere = fit_primitive(_sphere_mesh())
    assert sphere.kind == "sphere" and np.isclose(sphere.half[0], 0.03)
    lumpy = _sphere_mesh()
    lumpy[5] *= 1.3
    assert fit_primitive(lumpy) is None


def test_mesh_shapes_and_use_sharing(write_x3d) -> None:
    points = " ".join(f"{v:.6f}" for v in _cylinder_mesh().ravel())
    mesh = (
        '<Group DEF="group_ME_Cylinder"><Shape><IndexedFaceSet coordIndex="0 1 2 -1">'
        f'<Coordinate point="{points}"/></IndexedFaceSet></Shape></Group>'
    )
    legs = "".join(
        f'<Transform DEF="joint_{s}_TRANSFORM" translation="0 0 {z}">'
        + meta(type="hinge", range="-1 1")
        + f'<Transform DEF="{s}_TRANSFORM" translation="0 -0.05 0" rotation="1 0 0 1.5707963">'
        + f'<Transform DEF="{s}_ifs_TRANSFORM">'
        + (mesh if s == "a" else '<Group USE="group_ME_Cylinder"/>')
        + "</Transform></Transform></Transform>"
        for s, z in (("a", 0.05), ("b", -0.05))
    )
    model = _model(write_x3d(body(legs)))
    for name in ("a", "b"):
        geom = model.geom(name)
        assert geom.type == mujoco.mjtGeom.mjGEOM_CYLINDER
        assert np.allclose(geom.size[:2], [0.01, 0.04])


def test_unsupported_shape_names_the_object(write_x3d) -> None:
    path = write_x3d(body('<Transform DEF="cone_TRANSFORM"><Shape><Cone/></Shape></Transform>'))
    with pytest.raises(ConfigError, match=r"model\d\.x3d: object 'cone': a Cone shape is not"):
        read_x3d(path)


def test_a_mesh_that_is_no_primitive_is_refused(write_x3d) -> None:
    bad = '<Coordinate point="0 0 0 1 0 0 0 1 0 0 0 1 0.3 0.3 0.3"/>'
    path = write_x3d(
        body(
            f'<Transform DEF="blob_TRANSFORM"><Shape><IndexedFaceSet>{bad}</IndexedFaceSet>'
            "</Shape></Transform>"
        )
    )
    with pytest.raises(ConfigError, match=r"'blob': its mesh .* is not a box, cylinder or sphere"):
        read_x3d(path)


def test_sheared_shape_says_to_apply_scale(write_x3d) -> None:
    sheared = (
        '<Transform DEF="joint_j_TRANSFORM">'
        + meta(type="hinge", range="-1 1")
        + '<Transform DEF="squash_TRANSFORM" scale="1 3 1">'
        '<Transform DEF="leg_TRANSFORM" rotation="0 0 1 0.5">'
        '<Shape><Box size="0.02 0.02 0.02"/></Shape></Transform></Transform></Transform>'
    )
    with pytest.raises(ConfigError, match=r"part 'leg'.*shears.*Ctrl-A > Scale") as info:
        x3d_to_mjcf(write_x3d(body(sheared)), "robot")
    assert "object 'squash': its scale (1 3 1) is not applied" in str(info.value)


def test_shear_names_the_part_whose_scale_was_not_applied(write_x3d) -> None:
    # the body's scale is not applied; a marker turned inside it; a leg inside the marker
    leg = (
        '<Transform DEF="joint_j_TRANSFORM" rotation="0 0 1 0.5">'
        + meta(type="hinge", range="-1 1")
        + '<Transform DEF="leg_TRANSFORM" translation="0 -0.05 0">'
        '<Shape><Box size="0.02 0.1 0.02"/></Shape></Transform></Transform>'
    )
    scene = body(leg).replace('translation="0 0.1 0">', 'translation="0 0.1 0" scale="2 1 1">')
    with pytest.raises(ConfigError) as info:
        x3d_to_mjcf(write_x3d(scene), "robot")
    message = str(info.value)
    assert message.split(".x3d: ")[1].startswith("object 'body': its scale (2 1 1) is not")
    assert "shears the box of 'leg'" in message and "select 'body'" in message


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<X3D><Scene><Transform></X3D>", "malformed X3D"),
        ("<mujoco/>", "not <X3D>"),
        ("<X3D><head/></X3D>", "no <Scene>"),
        ('<X3D><Scene><Group USE="nothing"/></Scene></X3D>', 'USE="nothing"'),
        ("<X3D><Scene><Shape><Box/></Shape></Scene></X3D>", "not inside any named Transform"),
    ],
)
def test_bad_files_name_the_file(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "bad.x3d"
    path.write_text(text)
    with pytest.raises(ConfigError, match=r"bad\.x3d") as info:
        read_x3d(path)
    assert message in str(info.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="file not found"):
        read_x3d(tmp_path / "none.x3d")
