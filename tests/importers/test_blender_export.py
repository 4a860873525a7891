"""The Blender export script's part that runs outside Blender: custom properties -> metadata."""

from __future__ import annotations

from pathlib import Path

import pytest

from sim2real.importers.blender_export import add_metadata, clean_def
from sim2real.importers.markers import blender_def_name
from sim2real.importers.x3d import read_x3d

# what Blender's X3D exporter writes for a parent cube and a child marker (trimmed)
BLENDER = """<?xml version="1.0" encoding="UTF-8"?>
<X3D version="3.0" profile="Immersive">
\t<Scene>
\t\t<Transform DEF="torso_TRANSFORM"
\t\t           translation="0.000000 0.100000 0.000000"
\t\t           scale="1.000000 1.000000 1.000000"
\t\t           rotation="0.000000 0.707107 0.707107 3.141593"
\t\t           >
\t\t\t<Transform DEF="torso_ifs_TRANSFORM">
\t\t\t\t<Group DEF="group_ME_Cube"><Shape><Box size="0.2 0.1 0.04"/></Shape></Group>
\t\t\t</Transform>
\t\t\t<Transform DEF="joint_L1_hip_TRANSFORM"
\t\t\t           translation="0.1 0.0 0.0"
\t\t\t           >
\t\t\t</Transform>
\t\t</Transform>
\t</Scene>
</X3D>"""


def test_custom_properties_become_sim2real_metadata(tmp_path: Path) -> None:
    props = {
        "torso": {"mass": 1.0},
        "joint_L1.hip": {"type": "universal", "range": [-0.5, 0.5], "actuated": True, "kp": 3},
        "lamp": {},
    }
    path = tmp_path / "robot.x3d"
    path.write_text(add_metadata(BLENDER, props))
    objects = read_x3d(path)
    assert objects["torso"].fields == {"mass": "1.0"}
    assert objects["joint_L1_hip"].fields == {
        "type": "universal",
        "range": "-0.5 0.5",
        "actuated": "true",
        "kp": "3",
    }


def test_an_object_missing_from_the_export_is_named() -> None:
    with pytest.raises(KeyError, match="'ghost'"):
        add_metadata(BLENDER, {"ghost": {"type": "hinge"}})


@pytest.mark.parametrize("name", ["L1.femur", "left leg", "3rd", "a,b[c]", "plain"])
def test_names_are_cleaned_as_blender_does(name: str) -> None:
    assert clean_def(name) == blender_def_name(name)
    assert clean_def("L1.femur") == "L1_femur" and clean_def("3rd") == "_3rd"
