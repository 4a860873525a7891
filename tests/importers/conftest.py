"""A small hand-written X3D character to import and to break: a box body, two legs.

X3D is Y-up: ``translation="x y z"`` here is MuJoCo ``(-x, z, y)``. The body is a box at
height 0.1 m; each leg hangs from a hinge marker at the body's side.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

HEADER = (
    '<?xml version="1.0" encoding="UTF-8"?>\n<X3D version="3.0" profile="Immersive">\n<Scene>\n'
)
FOOTER = "</Scene>\n</X3D>\n"


def meta(**fields: str) -> str:
    """A sim2real MetadataSet holding ``fields`` as MetadataStrings."""
    inner = "".join(
        f'<MetadataString containerField="value" name="{k}" value=\'"{v}"\'/>'
        for k, v in fields.items()
    )
    return f'<MetadataSet containerField="metadata" name="sim2real">{inner}</MetadataSet>'


def leg(side: str, z: float, marker_fields: dict[str, str] | None = None) -> str:
    """A hinge marker at the body's side (X3D z = MuJoCo y) with a cylinder leg inside."""
    fields = {"type": "hinge", "range": "-0.5 0.5"} if marker_fields is None else marker_fields
    return (
        f'<Transform DEF="joint_{side}_hip_TRANSFORM" translation="0 0 {z}" '
        f'rotation="1 0 0 1.5707963">{meta(**fields) if fields else ""}'
        f'<Transform DEF="{side}_leg_TRANSFORM" translation="0 0 0.05" rotation="1 0 0 -1.5707963">'
        '<Shape><Appearance><Material diffuseColor="0.8 0.4 0.1"/></Appearance>'
        '<Cylinder radius="0.01" height="0.1"/></Shape></Transform></Transform>'
    )


def part(name: str, translation: str, shape: str) -> str:
    """An object ``name`` holding one shape (e.g. ``<Sphere radius="0.01"/>``)."""
    opening = f'<Transform DEF="{name}_TRANSFORM" translation="{translation}">'
    return f"{opening}<Shape>{shape}</Shape></Transform>"


def body(children: str, body_fields: dict[str, str] | None = None) -> str:
    extra = meta(**body_fields) if body_fields else ""
    return (
        f'<Transform DEF="body_TRANSFORM" translation="0 0.1 0">{extra}'
        '<Shape><Box size="0.2 0.04 0.1"/></Shape>'
        f"{children}</Transform>"
    )


def two_legs() -> str:
    return body(leg("left", 0.05) + leg("right", -0.05))


@pytest.fixture()
def write_x3d(tmp_path: Path) -> Callable[[str], Path]:
    """Write Scene content into a fresh .x3d file and return its path."""
    count = iter(range(1000))

    def write(scene: str) -> Path:
        path = tmp_path / f"model{next(count)}.x3d"
        path.write_text(HEADER + scene + "\n" + FOOTER)
        return path

    return write
