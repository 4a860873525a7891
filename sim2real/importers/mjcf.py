"""A body tree -> the character's MJCF (``<name>.xml``), checked by compiling it.

The model follows the bundled characters' layout (menagerie style): the servo model
once in a default class (for the actuated joints: a passive joint, ``actuated =
false``, gets only the damping, armature and friction loss its marker gives, MuJoCo's
zeros otherwise), one position actuator ``<joint>_act`` per actuated DOF with the
joint's range as its ``ctrlrange``, a free joint on the root body and a ``home``
keyframe in which the lowest point of the character touches z = 0.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import mujoco
import numpy as np

from sim2real import __version__
from sim2real.errors import ConfigError
from sim2real.importers.geometry import lowest_point
from sim2real.importers.markers import Body, Dof, Geom


@dataclass(frozen=True)
class ServoDefaults:
    """The servo model given to every joint and actuator unless a marker overrides it.

    Defaults: the bundled spider's Dynamixel XL430-W250 at 11.1 V (models/spider/README.md).

    Attributes:
        kp: position gain [N·m/rad]. kv: damping gain [N·m·s/rad].
        force: torque limit [N·m]. damping: joint damping [N·m·s/rad].
        armature: reflected rotor inertia [kg·m²]. frictionloss: dry friction [N·m].
    """

    kp: float = 5.16
    kv: float = 0.26
    force: float = 1.4
    damping: float = 0.234
    armature: float = 0.0053
    frictionloss: float = 0.03


_CONTACT = {"contype": "1", "conaffinity": "1", "friction": "1.0 0.005 0.0001", "solref": "0.004 1"}
_DEFAULT_RGBA = (0.6, 0.6, 0.65, 1.0)


def fmt(values) -> str:
    """Numbers as MJCF text: rounded to 1e-6, at most 6 significant digits, no ``-0``."""
    out = []
    for v in np.atleast_1d(np.asarray(values, dtype=float)):
        v = round(float(v), 6)  # 1 µm, 1e-6 rad: below what the export carries
        out.append(f"{v + 0.0:.6g}")  # + 0.0 turns -0.0 into 0.0
    return " ".join(out)


def _quat(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).reshape(-1))
    return quat if quat[0] >= 0 else -quat


def _frame_attrs(
    element: ET.Element, pos: np.ndarray, rot: np.ndarray | None, sphere: bool = False
) -> None:
    if np.max(np.abs(pos)) >= 5e-7:
        element.set("pos", fmt(pos))
    if rot is None or sphere:  # a sphere looks the same however it is turned
        return
    quat = _quat(rot)
    if abs(quat[0] - 1.0) >= 5e-7:
        element.set("quat", fmt(quat))


class _Writer:
    def __init__(self, name: str, servo: ServoDefaults) -> None:
        self.name, self.servo = name, servo
        self.actuators: list[tuple[Dof, dict[str, float]]] = []
        self.geom_names: dict[str, int] = {}

    def geom(self, parent: ET.Element, geom: Geom, pos: np.ndarray, rot: np.ndarray) -> None:
        count = self.geom_names.get(geom.part, 0)
        self.geom_names[geom.part] = count + 1
        name = geom.part if count == 0 else f"{geom.part}_{count}"
        placed = geom.placed
        size = placed.size[: {"box": 3, "ellipsoid": 3, "cylinder": 2, "sphere": 1}[placed.kind]]
        element = ET.SubElement(parent, "geom", name=name, type=placed.kind, size=fmt(size))
        local_pos = rot.T @ (placed.pos - pos)
        local_rot = rot.T @ placed.rot
        _frame_attrs(element, local_pos, local_rot, sphere=placed.kind == "sphere")
        if geom.mass is not None:
            element.set("mass", fmt(geom.mass))
        else:
            element.set("density", fmt(geom.density))
        element.set("rgba", fmt(geom.rgba or _DEFAULT_RGBA))

    def body(self, parent: ET.Element, body: Body, parent_pos, parent_rot) -> None:
        element = ET.SubElement(parent, "body", name=body.name)
        _frame_attrs(element, parent_rot.T @ (body.pos - parent_pos), parent_rot.T @ body.rot)
        if body.joint is None:
            element.set("childclass", self.name)
            ET.SubElement(element, "freejoint", name="root")
        else:
            joint = body.joint
            local = body.rot.T @ (joint.pos - body.pos)
            for dof in joint.dofs:
                attrs = {"name": dof.name}
                if joint.actuated:  # a passive joint has no servo: only its marker's fields
                    attrs["class"] = "servo"
                if np.max(np.abs(local)) >= 5e-7:
                    attrs["pos"] = fmt(local)
                attrs["axis"] = fmt(body.rot.T @ dof.axis)
                if dof.range is not None:
                    attrs["range"] = fmt(dof.range)
                for key in ("damping", "armature", "frictionloss"):
                    if key in joint.gains:
                        attrs[key] = fmt(joint.gains[key])
                ET.SubElement(element, "joint", attrs)
                if joint.actuated:
                    self.actuators.append((dof, joint.gains))
        for geom in body.geoms:
            self.geom(element, geom, body.pos, body.rot)
        for child in body.children:
            self.body(element, child, body.pos, body.rot)

    def defaults(self, root: ET.Element) -> None:
        top = ET.SubElement(ET.SubElement(root, "default"), "default", {"class": self.name})
        ET.SubElement(top, "geom", _CONTACT)
        servo = ET.SubElement(top, "default", {"class": "servo"})
        s = self.servo
        ET.SubElement(
            servo,
            "joint",
            damping=fmt(s.damping),
            armature=fmt(s.armature),
            frictionloss=fmt(s.frictionloss),
        )
        ET.SubElement(
            servo, "position", kp=fmt(s.kp), kv=fmt(s.kv), forcerange=fmt([-s.force, s.force])
        )

    def actuator_section(self, root: ET.Element) -> None:
        section = ET.SubElement(root, "actuator")
        for dof, gains in self.actuators:
            attrs = {"name": f"{dof.name}_act", "joint": dof.name, "class": "servo"}
            attrs["ctrlrange"] = fmt(dof.range)
            if "kp" in gains:
                attrs["kp"] = fmt(gains["kp"])
            if "kv" in gains:
                attrs["kv"] = fmt(gains["kv"])
            if "force" in gains:
                attrs["forcerange"] = fmt([-gains["force"], gains["force"]])
            ET.SubElement(section, "position", attrs)


def _homes(root: Body) -> dict[str, float]:
    homes, stack = {}, [root]
    while stack:
        body = stack.pop()
        if body.joint is not None:
            homes.update({d.name: d.home for d in body.joint.dofs})
        stack.extend(body.children)
    return homes


def _home_key(xml: str, homes: dict[str, float]) -> tuple[np.ndarray, np.ndarray, float]:
    """qpos and ctrl of the home pose, and how far [m] to lift the root for z_min = 0."""
    model = compile_mjcf(xml)
    data = mujoco.MjData(model)
    qpos = model.qpos0.copy()
    for j in range(1, model.njnt):
        qpos[model.jnt_qposadr[j]] = homes.get(model.joint(j).name, 0.0)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    lows = [
        lowest_point(
            mujoco.mjtGeom(model.geom_type[g]).name.removeprefix("mjGEOM_").lower(),
            model.geom_size[g],
            data.geom_xpos[g],
            data.geom_xmat[g].reshape(3, 3),
        )
        for g in range(model.ngeom)
    ]
    lift = -min(lows)
    qpos[2] += lift
    ctrl = np.array([qpos[model.jnt_qposadr[model.actuator_trnid[a, 0]]] for a in range(model.nu)])
    return qpos, ctrl, lift


def compile_mjcf(xml: str) -> mujoco.MjModel:
    """Compile MJCF text; a refusal is a ConfigError (it would be an importer bug)."""
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise ConfigError(f"the imported model does not compile: {exc}") from exc


def build_mjcf(name: str, root: Body, source: str, servo: ServoDefaults | None = None) -> str:
    """The MJCF text of the character ``name`` whose root body is ``root``.

    Args:
        source: where it came from, for the header comment (e.g. ``hexapod.x3d``).
    """
    writer = _Writer(name, servo or ServoDefaults())
    model = ET.Element("mujoco", model=name)
    ET.SubElement(model, "compiler", angle="radian", autolimits="true")
    writer.defaults(model)
    world = ET.SubElement(model, "worldbody")
    writer.body(world, root, np.zeros(3), np.eye(3))
    if not writer.actuators:
        raise ConfigError(f"{source}: no actuated joint; a character needs at least one")
    writer.actuator_section(model)

    def text() -> str:
        ET.indent(model, space="  ")
        return ET.tostring(model, encoding="unicode")

    qpos, ctrl, lift = _home_key(text(), _homes(root))
    root_element = world.find("body")
    root_pos = root.pos + np.array([0.0, 0.0, lift])
    root_element.set("pos", fmt(root_pos))
    qpos[:3] = root_pos
    keyframe = ET.SubElement(model, "keyframe")
    ET.SubElement(keyframe, "key", name="home", qpos=fmt(qpos), ctrl=fmt(ctrl))
    header = (
        f"<!--\n  {name}: imported from {source} by `sim2real import-x3d` (sim2real "
        f"{__version__}).\n  Edit the X3D file and import it again rather than this file.\n"
        "  Units: SI (m, kg, rad, N*m, s). Servo model: default class 'servo'.\n-->\n"
    )
    xml = header + text() + "\n"
    compile_mjcf(xml)
    return xml
