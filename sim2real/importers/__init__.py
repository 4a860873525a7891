"""Characters from modelling tools: Blender-exported X3D with joint markers -> MJCF.

``import_x3d(x3d_file, out)`` reads the X3D file (:mod:`.x3d`), turns its parts and
joint markers into a body tree (:mod:`.markers`, which documents the marker fields),
writes the MJCF (:mod:`.mjcf`) and a task skeleton (:mod:`.character_files`). The CLI
is ``sim2real import-x3d`` (``sim2real/cli/importers.py``). URDF models need no import:
a task.toml may name one directly (``sim2real.sim.urdf``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sim2real.errors import ConfigError
from sim2real.importers.character_files import character_files, write_character
from sim2real.importers.markers import Body, assemble
from sim2real.importers.mjcf import ServoDefaults, build_mjcf
from sim2real.importers.x3d import read_x3d

__all__ = ["ImportResult", "ServoDefaults", "import_x3d", "x3d_to_mjcf"]


@dataclass(frozen=True)
class ImportResult:
    """What an import wrote: the files, the root body, the joints and actuated DOFs."""

    written: tuple[Path, ...]
    root_body: str
    n_bodies: int
    joints: tuple[str, ...]
    actuated: tuple[str, ...]


def x3d_to_mjcf(
    x3d_file: Path, name: str, density: float = 1000.0, servo: ServoDefaults | None = None
) -> tuple[str, Body]:
    """The MJCF text of the character in ``x3d_file`` and its body tree."""
    x3d_file = Path(x3d_file)
    root = assemble(x3d_file, read_x3d(x3d_file), density)
    return build_mjcf(name, root, x3d_file.name, servo), root


def _walk(body: Body):
    yield body
    for child in body.children:
        yield from _walk(child)


def import_x3d(
    x3d_file: Path,
    out: Path,
    name: str | None = None,
    force: bool = False,
    density: float = 1000.0,
    model_only: bool = False,
    servo: ServoDefaults | None = None,
) -> ImportResult:
    """Import ``x3d_file`` into the character folder ``out`` (named after it by default).

    Raises:
        ConfigError: bad X3D, bad markers, or files in ``out`` that ``force`` would replace.
    """
    out = Path(out)
    name = name or out.resolve().name
    if not name.isidentifier():
        raise ConfigError(
            f"{out}: {name!r} is not a usable character name (letters, digits, _); pass --name"
        )
    xml, root = x3d_to_mjcf(x3d_file, name, density, servo)
    files = character_files(name, xml, root.name, Path(x3d_file).name)
    if model_only:
        files = {f"{name}.xml": xml}
    written = write_character(out, files, force)
    bodies = list(_walk(root))
    dofs = [d for b in bodies if b.joint for d in b.joint.dofs]
    actuated = [d.name for b in bodies if b.joint and b.joint.actuated for d in b.joint.dofs]
    return ImportResult(
        written=tuple(written),
        root_body=root.name,
        n_bodies=len(bodies),
        joints=tuple(d.name for d in dofs),
        actuated=tuple(actuated),
    )
