"""``sim2real import-x3d``: a Blender-exported X3D file -> a character folder.

Registered by ``sim2real.cli.main``; errors are ConfigErrors, so the CLI exits 2 with a
message that names the file and the marker or part.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sim2real.cli.options import SubParsers, positive_float


def register(sub: SubParsers) -> None:
    """Add ``import-x3d`` to the CLI's subcommands."""
    parser = sub.add_parser(
        "import-x3d",
        help="X3D exported from Blender (boxes, cylinders, spheres, joint markers) -> "
        "a character folder",
        description="Turn an X3D file into models/NAME/: NAME.xml (bodies, geoms, joints, "
        "position actuators, home keyframe), scene.xml and a task.toml skeleton. Joint "
        "markers are objects named joint_<name> whose metadata (Blender custom properties) "
        "give type, range and gains: see models/hexapod/README.md. Nothing is written "
        "unless the folder loads as a character.",
    )
    parser.add_argument("x3d", type=Path, help="the .x3d file")
    parser.add_argument(
        "-o", "--out", type=Path, required=True, help="the character folder (models/NAME/)"
    )
    parser.add_argument("--name", default=None, help="character name (default: the folder's name)")
    parser.add_argument(
        "--density",
        type=positive_float,
        default=1000.0,
        help="kg/m^3 of parts that give neither density nor mass (default 1000)",
    )
    parser.add_argument(
        "--model-only",
        action="store_true",
        help="write NAME.xml only, keeping the folder's scene.xml and task.toml",
    )
    parser.add_argument("--force", action="store_true", help="replace files the folder already has")
    parser.set_defaults(run=run_import)


def run_import(args: argparse.Namespace) -> int:
    """Run ``import-x3d``; returns the exit status."""
    from sim2real.importers import import_x3d

    result = import_x3d(
        args.x3d,
        args.out,
        name=args.name,
        force=args.force,
        density=args.density,
        model_only=args.model_only,
    )
    names = ", ".join(p.name for p in result.written)
    print(
        f"imported {args.x3d}: {result.n_bodies} bodies (root {result.root_body!r}), "
        f"{len(result.joints)} joint DOFs, {len(result.actuated)} actuated; wrote {names} "
        f"in {args.out}. Next: sim2real anneal {args.out}"
    )
    return 0
