"""Real Blender (the ``bpy`` module): build, export with sim2real's script, import, anneal.

Skipped where ``bpy`` does not import (CI does not install it): ``pip install bpy``
(Python 3.11 gets Blender 5.0), see models/hexapod/README.md.
"""

from __future__ import annotations

import csv
import importlib.util
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from sim2real.characters import character_dir
from sim2real.cli import main
from sim2real.importers import blender_export, import_x3d

bpy = pytest.importorskip("bpy")

HEXAPOD = character_dir("hexapod")


def _add(kind: str, name: str, location, rotation=(0.0, 0.0, 0.0), **size):
    add = {
        "cube": bpy.ops.mesh.primitive_cube_add,
        "cylinder": bpy.ops.mesh.primitive_cylinder_add,
        "sphere": bpy.ops.mesh.primitive_uv_sphere_add,
    }[kind]
    add(location=location, rotation=rotation, **size)
    obj = bpy.context.object
    obj.name = name
    return obj


def _parent(child, to) -> None:
    """Ctrl-P > Object (keep transform)."""
    child.parent = to
    child.matrix_parent_inverse = to.matrix_world.inverted()


def _build_creature() -> None:
    """A box body, four hinged legs (markers as models/hexapod/README.md says), a tail."""
    bpy.ops.wm.read_homefile(use_empty=True)
    body = _add("cube", "body", (0.0, 0.0, 0.12))
    body.scale = (0.12, 0.06, 0.02)
    bpy.ops.object.transform_apply(location=False, rotation=False, scale=True)
    body["mass"] = 0.8
    for name, x, y in (
        ("FL", 0.1, 0.06),
        ("FR", 0.1, -0.06),
        ("BL", -0.1, 0.06),
        ("BR", -0.1, -0.06),
    ):
        marker = _add("cube", f"joint_{name}.hip", (x, y, 0.12), (math.pi / 2, 0, 0), size=0.01)
        marker["type"] = "hinge"  # about the marker's local z: sideways (Blender y)
        marker["range"] = [-0.6, 0.6]
        leg = _add("cylinder", f"{name}.leg", (x, y, 0.07), vertices=12, radius=0.01, depth=0.1)
        foot = _add(
            "sphere", f"{name}.foot", (x, y, 0.015), segments=12, ring_count=6, radius=0.015
        )
        bpy.context.view_layer.update()
        _parent(marker, body)
        _parent(leg, marker)
        _parent(foot, leg)  # welded to the leg: no marker between them
    tail_marker = _add("cube", "joint_tail", (-0.12, 0.0, 0.12), (math.pi / 2, 0, 0), size=0.01)
    tail_marker["type"] = "hinge"
    tail_marker["actuated"] = False
    tail = _add(
        "cylinder", "tail", (-0.17, 0.0, 0.12), (0, math.pi / 2, 0), radius=0.005, depth=0.1
    )
    bpy.context.view_layer.update()
    _parent(tail_marker, body)
    _parent(tail, tail_marker)
    bpy.context.view_layer.update()


def test_blender_creature_exports_imports_and_anneals(tmp_path: Path) -> None:
    _build_creature()
    x3d = tmp_path / "creature.x3d"
    assert blender_export.export(x3d) == (15, 6)  # 6 objects have custom properties
    blend = tmp_path / "creature.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    again = tmp_path / "again.x3d"  # the same scene through `python blender_export.py`
    script = [sys.executable, blender_export.__file__, str(blend), str(again)]
    subprocess.run(script, check=True, capture_output=True, timeout=120)
    assert again.read_text().replace("again.x3d", "creature.x3d") == x3d.read_text()

    out = tmp_path / "creature"
    assert main(["import-x3d", str(x3d), "-o", str(out)]) == 0
    xml = (out / "creature.xml").read_text()
    for name in ("FL_hip", "BR_hip_act", 'name="tail"', 'name="FL_foot"'):
        assert name in xml
    assert "tail_act" not in xml  # the passive tail has no actuator
    run = tmp_path / "run"
    args = ["anneal", str(out), "--iterations", "20", "--episode-seconds", "1", "--seed", "1"]
    assert main([*args, "--out", str(run), "--quiet"]) == 0
    rows = list(csv.DictReader((run / "anneal.csv").open()))
    assert len(rows) == 21 and rows[-1]["iteration"] == "20"


def _same_mjcf(fresh: str, shipped: str, atol: float = 2e-6) -> None:
    """The same elements and attributes; numbers equal to ``atol`` (the export's rounding)."""
    a = ET.fromstring(fresh.split("-->", 1)[1])
    b = ET.fromstring(shipped.split("-->", 1)[1])
    pairs = list(zip(a.iter(), b.iter(), strict=True))
    for x, y in pairs:
        assert x.tag == y.tag and list(x.attrib) == list(y.attrib), (x.attrib, y.attrib)
        for key, value in x.attrib.items():
            try:
                numbers = (
                    np.array(value.split(), dtype=float),
                    np.array(y.get(key).split(), dtype=float),
                )
            except ValueError:
                assert value == y.get(key), (x.tag, key)
                continue
            assert np.allclose(*numbers, rtol=0, atol=atol), (x.tag, x.get("name"), key)


def test_hexapod_re_exported_imports_to_the_same_model(tmp_path: Path) -> None:
    spec = importlib.util.spec_from_file_location("make_hexapod", HEXAPOD / "make_hexapod.py")
    make_hexapod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_hexapod)
    make_hexapod.build()  # the scene models/hexapod/hexapod.x3d was exported from
    x3d = tmp_path / "hexapod.x3d"
    assert blender_export.export(x3d) == (33, 33)
    out = tmp_path / "hexapod"
    import_x3d(x3d, out)
    _same_mjcf((out / "hexapod.xml").read_text(), (HEXAPOD / "hexapod.xml").read_text())
    for file in ("scene.xml", "task.toml"):
        assert (out / file).read_text() == (HEXAPOD / file).read_text()
