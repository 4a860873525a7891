"""The example models/hexapod: imported from a Blender-exported X3D, no code of its own."""

from __future__ import annotations

import csv
import itertools
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from sim2real.characters import available_characters, character_dir
from sim2real.cli import main
from sim2real.importers import import_x3d
from sim2real.sim.character import load_character

HEXAPOD = character_dir("hexapod")
DOFS = {"hinge": 1, "universal": 2, "ball": 3, "fixed": 0}


def _markers() -> dict[str, dict[str, str]]:
    """Each joint marker of the X3D file and its metadata, read with nothing but ElementTree."""
    markers = {}
    for transform in ET.parse(HEXAPOD / "hexapod.x3d").getroot().iter("Transform"):
        name = transform.get("DEF", "").removesuffix("_TRANSFORM")
        metadata = transform.find("MetadataSet[@name='sim2real']")
        if name.startswith("joint_") and metadata is not None:
            markers[name] = {m.get("name"): m.get("value").strip("\"'") for m in metadata}
    return markers


@pytest.fixture(scope="module")
def hexapod():
    return load_character("hexapod")


def test_hexapod_is_a_bundled_character() -> None:
    assert "hexapod" in available_characters()
    generator = ET.parse(HEXAPOD / "hexapod.x3d").getroot().find("head/meta[@name='generator']")
    assert generator.get("content").startswith("Blender")  # exported by Blender itself


def test_joints_and_dofs_match_the_markers(hexapod) -> None:
    markers = _markers()
    assert len(markers) == 13  # 6 hips, 6 knees, the head mount
    expected = []
    for name, fields in markers.items():
        n = DOFS[fields["type"]]
        if n == 0:
            continue
        names = fields.get("dof_names", "").split() or [name.removeprefix("joint_")]
        ranges = [float(v) for v in fields["range"].split()]
        pairs = ranges * n if len(ranges) == 2 else ranges
        expected += [(dof, (pairs[2 * i], pairs[2 * i + 1])) for i, dof in enumerate(names)]
    model = hexapod.scene.model
    assert model.nv == 6 + len(expected) == 6 + 18
    assert hexapod.scene.joint_names == tuple(name for name, _ in expected)
    assert np.allclose(hexapod.scene.joint_range, [r for _, r in expected])
    assert [model.actuator(i).name for i in range(model.nu)] == [f"{n}_act" for n, _ in expected]
    # the fixed marker welds the head: a body with no joint
    head = model.body("head").id
    assert model.body_jntnum[head] == 0 and model.body_parentid[head] == model.body("torso").id


def test_universal_hips_yaw_then_pitch(hexapod) -> None:
    model = hexapod.scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, hexapod.scene.home_key_id)
    mujoco.mj_forward(model, data)
    for leg in ("L1", "L2", "L3", "R1", "R2", "R3"):
        yaw = data.xaxis[model.joint(f"{leg}_yaw").id]
        pitch = data.xaxis[model.joint(f"{leg}_pitch").id]
        assert np.allclose(yaw, [0, 0, 1], atol=1e-6)
        assert abs(pitch[2]) < 1e-6
        # the pitch axis lies across the leg: perpendicular to the hip->knee direction
        knee = (
            data.xanchor[model.joint(f"{leg}_knee").id] - data.xanchor[model.joint(f"{leg}_yaw").id]
        )
        assert abs(np.dot(pitch, knee)) < 1e-6 and np.linalg.norm(knee) > 0.06


def test_masses_come_from_the_marker_fields(hexapod) -> None:
    model = hexapod.scene.model
    assert np.isclose(model.body("torso").mass[0], 1.0)
    assert np.isclose(model.body("L1_femur").mass[0], 0.075)
    tibia = model.geom("L1_tibia")
    volume = np.pi * tibia.size[0] ** 2 * 2 * tibia.size[1] + 4 / 3 * np.pi * 0.012**3
    assert np.isclose(model.body("L1_tibia").mass[0], 1240 * volume, rtol=1e-4)


def test_home_pose_stands(hexapod) -> None:
    model = hexapod.scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, hexapod.scene.home_key_id)
    start = data.qpos[2]
    mujoco.mj_step(model, data, nstep=1000)  # 2 s holding the home targets
    assert 0.8 * start < data.qpos[2] <= start + 1e-3
    assert 1.0 - 2.0 * (data.qpos[4] ** 2 + data.qpos[5] ** 2) > 0.99  # upright


def _strip_header(text: str) -> str:
    return text.split("-->", 1)[1]


def test_shipped_model_is_what_the_importer_makes(tmp_path: Path) -> None:
    out = tmp_path / "hexapod"
    import_x3d(HEXAPOD / "hexapod.x3d", out)
    for file in ("hexapod.xml", "scene.xml", "task.toml"):
        shipped, fresh = (HEXAPOD / file).read_text(), (out / file).read_text()
        if file.endswith(".xml"):
            shipped, fresh = _strip_header(shipped), _strip_header(fresh)
        assert fresh == shipped, f"{file}: re-import models/hexapod/hexapod.x3d with --force"


def test_anneals_100_iterations_with_no_code_of_its_own(tmp_path: Path) -> None:
    out = tmp_path / "run"
    args = ["anneal", "hexapod", "--iterations", "100", "--episode-seconds", "2"]
    assert main([*args, "--seed", "3", "--out", str(out), "--quiet"]) == 0
    rows = list(csv.DictReader((out / "anneal.csv").open()))
    assert len(rows) == 101 and rows[-1]["iteration"] == "100"
    best = [float(r["best_fitness"]) for r in rows]
    assert all(b2 >= b1 for b1, b2 in itertools.pairwise(best))
    assert best[-1] > best[0]  # annealing found a better gait than the random start
    policy = json.loads((out / "policy.json").read_text())
    assert policy["character"] == "hexapod" and len(policy["joint_names"]) == 18
