"""Joint markers: what each field does, and a clear error for every bad marker."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import body, leg, meta, part, two_legs

from sim2real.errors import ConfigError
from sim2real.importers import x3d_to_mjcf


def _model(path) -> mujoco.MjModel:
    xml, _ = x3d_to_mjcf(path, "robot")
    return mujoco.MjModel.from_xml_string(xml)


def _world_axis(model: mujoco.MjModel, joint: str) -> np.ndarray:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return data.xaxis[model.joint(joint).id]


def test_hinges_become_joints_and_position_actuators(write_x3d) -> None:
    model = _model(write_x3d(two_legs()))
    assert [model.joint(j).name for j in range(model.njnt)] == ["root", "left_hip", "right_hip"]
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert [model.actuator(a).name for a in range(model.nu)] == ["left_hip_act", "right_hip_act"]
    assert np.allclose(model.jnt_range[1:], [[-0.5, 0.5]] * 2)
    assert np.allclose(model.actuator_ctrlrange, [[-0.5, 0.5]] * 2)
    assert np.allclose(model.actuator_gainprm[:, 0], 5.16)  # the servo class defaults
    # the hinge turns about the marker's local z: X3D (0, -1, 0) after its rotation: down
    assert np.allclose(_world_axis(model, "left_hip"), [0, 0, -1], atol=1e-6)
    assert np.allclose(model.key_qpos[model.key("home").id][7:], 0.0)


def test_marker_fields_set_axes_names_gains_and_home(write_x3d) -> None:
    fields = {
        "type": "universal",
        "axes": "yx",
        "dof_names": "hip_pitch hip_roll",
        "range": "-0.5 0.5 -0.2 0.3",
        "kp": "3.0",
        "kv": "0.1",
        "force": "0.8",
        "damping": "0.05",
        "home": "0.1 -0.1",
    }
    model = _model(write_x3d(body(leg("left", 0.05, fields) + leg("right", -0.05))))
    names = [model.joint(j).name for j in range(model.njnt)]
    assert names == ["root", "hip_pitch", "hip_roll", "right_hip"]
    assert np.allclose(_world_axis(model, "hip_pitch"), [0, 1, 0], atol=1e-6)  # marker y
    # marker x is X3D x, which is MuJoCo (and Blender) -x
    assert np.allclose(_world_axis(model, "hip_roll"), [-1, 0, 0], atol=1e-6)
    assert np.allclose(model.jnt_range[1:3], [[-0.5, 0.5], [-0.2, 0.3]])
    act = model.actuator("hip_pitch_act")
    assert np.isclose(act.gainprm[0], 3.0) and np.isclose(act.biasprm[2], -0.1)
    assert np.allclose(act.forcerange, [-0.8, 0.8])
    assert np.isclose(model.dof_damping[model.joint("hip_pitch").dofadr[0]], 0.05)
    assert np.isclose(model.actuator("right_hip_act").gainprm[0], 5.16)
    home = model.key_qpos[model.key("home").id]
    assert np.allclose(
        home[[model.joint(n).qposadr[0] for n in ("hip_pitch", "hip_roll")]], [0.1, -0.1]
    )


def test_ball_is_three_servoable_hinges_and_fixed_welds(write_x3d) -> None:
    ball = {"type": "ball", "range": "-0.3 0.3"}
    model = _model(
        write_x3d(body(leg("left", 0.05, ball) + leg("right", -0.05, {"type": "fixed"})))
    )
    assert [model.joint(j).name for j in range(1, model.njnt)] == [
        "left_hip_z",
        "left_hip_y",
        "left_hip_x",
    ]
    assert model.nu == 3
    right = model.body("right_leg").id
    assert model.body_jntnum[right] == 0 and model.body_parentid[right] == model.body("body").id


def test_unactuated_joint_needs_no_range(write_x3d) -> None:
    passive = {"type": "hinge", "actuated": "false"}
    model = _model(write_x3d(body(leg("left", 0.05, passive) + leg("right", -0.05))))
    assert [model.actuator(a).name for a in range(model.nu)] == ["right_hip_act"]
    assert not model.jnt_limited[model.joint("left_hip").id]


def test_parts_inside_parts_are_welded(write_x3d) -> None:
    foot = part("foot", "0 -0.05 0", '<Sphere radius="0.01"/>')
    scene = two_legs().replace(
        "</Shape></Transform></Transform>", "</Shape>" + foot + "</Transform></Transform>", 1
    )
    model = _model(write_x3d(scene))
    assert model.geom("foot").bodyid == model.body("left_leg").id
    assert model.nbody == 4  # world, body, two legs: the foot is no body of its own


def test_home_keyframe_stands_on_the_floor(write_x3d) -> None:
    model = _model(write_x3d(two_legs()))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_kinematics(model, data)
    leg = model.geom("left_leg").id
    assert np.isclose(data.geom_xpos[leg][2] - model.geom_size[leg][1], 0.0, atol=1e-6)


def _error(write_x3d, scene: str) -> str:
    with pytest.raises(ConfigError) as info:
        x3d_to_mjcf(write_x3d(scene), "robot")
    message = str(info.value)
    assert ".x3d: " in message  # every error names the file
    return message


def test_unknown_body_names_the_marker_and_suggests(write_x3d) -> None:
    fields = {"type": "hinge", "range": "-1 1", "child": "rigth_leg"}
    message = _error(write_x3d, body(leg("left", 0.05, fields) + leg("right", -0.05)))
    assert "joint marker 'joint_left_hip': child: unknown body 'rigth_leg'" in message
    assert "did you mean 'right_leg'" in message


def test_marker_naming_a_marker_as_parent(write_x3d) -> None:
    fields = {"type": "hinge", "range": "-1 1", "parent": "joint_right_hip"}
    message = _error(write_x3d, body(leg("left", 0.05, fields) + leg("right", -0.05)))
    assert "parent: 'joint_right_hip' is a joint marker, not a part" in message


@pytest.mark.parametrize(
    ("fields", "expected"),
    [
        ({"range": "-1 1"}, "'joint_left_hip': type: missing field"),
        ({"type": "hinge"}, "'joint_left_hip': range: missing field"),
        ({"type": "slider", "range": "-1 1"}, "'slider' is not a joint type"),
        ({"type": "hinge", "range": "1 -1"}, "range: low 1.0 must be below high -1.0"),
        ({"type": "hinge", "range": "-1 1 0"}, "range: expected 2 or 2 number(s)"),
        ({"type": "hinge", "range": "-1 1", "kp": "-2"}, "kp: -2.0 must be > 0"),
        ({"type": "hinge", "range": "-1 1", "home": "2"}, "home: 2.0 rad is outside"),
        ({"type": "hinge", "range": "-1 1", "axes": "zy"}, "axes: a hinge joint needs 1"),
        ({"type": "hinge", "range": "-1 1", "rnage": "0"}, "rnage: unknown field(s)"),
        ({"type": "fixed", "range": "-1 1"}, "'fixed joint marker' 'joint_left_hip'"),
    ],
)
def test_bad_fields_name_marker_and_field(write_x3d, fields, expected) -> None:
    message = _error(write_x3d, body(leg("left", 0.05, fields) + leg("right", -0.05)))
    assert expected.replace("'fixed joint marker' ", "fixed joint marker ") in message


def test_marker_with_no_child(write_x3d) -> None:
    lonely = (
        '<Transform DEF="joint_lonely_TRANSFORM">'
        + meta(type="hinge", range="-1 1")
        + "</Transform>"
    )
    message = _error(write_x3d, body(leg("left", 0.05) + lonely))
    assert "'joint_lonely': child: missing field" in message


def test_marker_with_two_parts_inside(write_x3d) -> None:
    extra = '<Transform DEF="extra_TRANSFORM"><Shape><Sphere radius="0.01"/></Shape></Transform>'
    scene = two_legs().replace(
        meta(type="hinge", range="-0.5 0.5"), meta(type="hinge", range="-0.5 0.5") + extra, 1
    )
    message = _error(write_x3d, scene)
    assert "2 parts are inside the marker (extra, left_leg)" in message


def test_two_markers_moving_one_part_is_a_loop(write_x3d) -> None:
    second = (
        '<Transform DEF="joint_again_TRANSFORM">'
        + meta(type="hinge", range="-1 1", child="left_leg")
        + "</Transform>"
    )
    message = _error(write_x3d, body(leg("left", 0.05) + second))
    assert "'joint_left_hip' and 'joint_again' both move part 'left_leg'" in message


def test_cycle_names_its_markers(write_x3d) -> None:
    a = part("a", "1 0 0", '<Sphere radius="0.01"/>')
    b = part("b", "2 0 0", '<Sphere radius="0.01"/>')
    ab = (
        '<Transform DEF="joint_ab_TRANSFORM">'
        + meta(type="hinge", range="-1 1", parent="a", child="b")
        + "</Transform>"
    )
    ba = (
        '<Transform DEF="joint_ba_TRANSFORM">'
        + meta(type="hinge", range="-1 1", parent="b", child="a")
        + "</Transform>"
    )
    message = _error(write_x3d, two_legs() + a + b + ab + ba)
    assert "form a cycle" in message and "joint_ab" in message and "joint_ba" in message
    assert "a -> b -> a" in message or "b -> a -> b" in message


def test_self_loop_through_a_weld(write_x3d) -> None:
    fields = {"type": "hinge", "range": "-1 1", "parent": "left_leg", "child": "body"}
    message = _error(write_x3d, body(leg("left", 0.05, fields)))
    assert "connects part" in message or "cycle" in message


def test_unconnected_part(write_x3d) -> None:
    stray = '<Transform DEF="stray_TRANSFORM" translation="1 0 0"><Shape><Box/></Shape></Transform>'
    message = _error(write_x3d, two_legs() + stray)
    assert "parts body, stray are connected to nothing" in message
    assert "type fixed" in message


def test_blender_names_in_fields_are_cleaned(write_x3d) -> None:
    # Blender calls the object "right.leg"; its exporter writes DEF="right_leg_TRANSFORM"
    fields = {"type": "hinge", "range": "-1 1", "child": "right.leg"}
    scene = body(
        leg("left", 0.05)
        + '<Transform DEF="joint_x_TRANSFORM">'
        + meta(**fields)
        + "</Transform>"
        + part("right_leg", "0 -0.05 -0.05", '<Box size="0.02 0.1 0.02"/>')
    )
    model = _model(write_x3d(scene))
    assert model.body("right_leg").id > 0 and model.joint("x").id > 0


def test_loop_names_the_child_field_or_the_hierarchy(write_x3d) -> None:
    second = (
        '<Transform DEF="joint_again_TRANSFORM">'
        + meta(type="hinge", range="-1 1", child="left_leg")
        + "</Transform>"
    )
    message = _error(write_x3d, body(leg("left", 0.05) + second))
    assert "'joint_left_hip': child 'left_leg' (the part inside it)" in message
    assert "'joint_again': child 'left_leg' (its child field)" in message


def test_cycle_names_the_parent_and_child_fields(write_x3d) -> None:
    a = part("a", "1 0 0", '<Sphere radius="0.01"/>')
    b = part("b", "2 0 0", '<Sphere radius="0.01"/>')
    ab, ba = (
        f'<Transform DEF="joint_{p}{c}_TRANSFORM">'
        + meta(type="hinge", range="-1 1", parent=p, child=c)
        + "</Transform>"
        for p, c in ("ab", "ba")
    )
    message = _error(write_x3d, two_legs() + a + b + ab + ba)
    assert "'joint_ab': parent 'a' (its parent field), child 'b' (its child field)" in message
    assert "'joint_ba': parent 'b' (its parent field), child 'a' (its child field)" in message
    assert "change the parent field of one marker" in message


def test_self_loop_names_the_parent_field(write_x3d) -> None:
    fields = {"type": "hinge", "range": "-1 1", "parent": "left_leg", "child": "body"}
    message = _error(write_x3d, body(leg("left", 0.05, fields)))
    assert "parent 'left_leg' (its parent field) is welded to its child 'body'" in message


TAIL = (  # a passive hinge about MuJoCo y at the body's back; the tail sticks out along -x
    '<Transform DEF="joint_tail_TRANSFORM" translation="0.1 0 0">{meta}'
    '<Transform DEF="tail_TRANSFORM" translation="0.06 0 0" rotation="0 0 1 1.5707963">'
    '<Shape><Cylinder radius="0.005" height="0.1"/></Shape></Transform></Transform>'
)


def _swing(path, joint: str, seconds: float) -> float:
    """The most [rad] ``joint`` turns in ``seconds`` with the root body held in the air."""
    xml, _ = x3d_to_mjcf(path, "robot")
    xml = xml.replace('<freejoint name="root" />', "").split("<keyframe>")[0] + "</mujoco>"
    model = mujoco.MjModel.from_xml_string(xml)  # no free joint: the body is fixed
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # the tail may touch the body
    data = mujoco.MjData(model)
    angles = []
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
        angles.append(abs(data.qpos[model.joint(joint).qposadr[0]]))
    return float(max(angles))


def test_passive_joint_gets_only_what_its_marker_says(write_x3d) -> None:
    tail = TAIL.format(meta=meta(type="hinge", actuated="false"))
    path = write_x3d(body(leg("left", 0.05) + tail))
    model = _model(path)
    dof = model.joint("tail").dofadr[0]
    assert model.dof_armature[dof] == model.dof_frictionloss[dof] == model.dof_damping[dof] == 0
    servo = model.joint("left_hip").dofadr[0]  # an actuated joint keeps the servo class
    assert np.isclose(model.dof_armature[servo], 0.0053)
    assert np.isclose(model.dof_frictionloss[servo], 0.03)
    assert _swing(path, "tail", 2.0) > 0.1  # it swings under gravity (main: 0.002 rad)
    given = meta(type="hinge", actuated="false", damping="0.01", frictionloss="0.002")
    model = _model(write_x3d(body(leg("left", 0.05) + TAIL.format(meta=given))))
    dof = model.joint("tail").dofadr[0]
    assert np.isclose(model.dof_damping[dof], 0.01) and model.dof_armature[dof] == 0
    assert np.isclose(model.dof_frictionloss[dof], 0.002)
