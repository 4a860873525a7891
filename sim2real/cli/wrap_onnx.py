"""``sim2real wrap-onnx``: an ONNX policy trained elsewhere, given sim2real's metadata."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sim2real.cli.options import SubParsers


def register(sub: SubParsers) -> None:
    """Add ``wrap-onnx`` to the CLI's subcommands."""
    wrap = sub.add_parser(
        "wrap-onnx",
        help="an ONNX policy trained on a sim2real env -> a policy deploy and evaluate run",
        description="Take an ONNX policy trained on a sim2real Gymnasium env (sim2real.envs: "
        "one observation vector in, one normalized action in [-1, 1] per joint out, in the "
        "env's joint order), check its sizes against the character's env, map its actions to "
        "PD targets [rad] as the env does, and write it with the metadata `sim2real deploy` "
        "and `sim2real evaluate` read (character, joints, control period, observations). A "
        "policy that reads only qpos:/qvel: observations also runs on the rig.",
    )
    wrap.add_argument("model", type=Path, help="the trained .onnx file")
    wrap.add_argument(
        "--character",
        required=True,
        help="the character it was trained on: a bundled name (spider) or a model folder",
    )
    wrap.add_argument(
        "--observations",
        default=None,
        help="comma-separated observation names it reads, in order (default: the env's "
        "default observations: the task's, then qpos:<joint> and qvel:<joint> of every joint)",
    )
    wrap.add_argument("-o", "--out", type=Path, required=True, help="the .onnx file to write")
    wrap.add_argument("--force", action="store_true", help="overwrite --out")
    wrap.set_defaults(run=run_wrap_onnx)


def run_wrap_onnx(args: argparse.Namespace) -> int:
    """Run ``wrap-onnx``; exit status."""
    from sim2real.envs.wrap import wrap_onnx

    names = None
    if args.observations is not None:
        names = tuple(n.strip() for n in args.observations.split(",") if n.strip())
    done = wrap_onnx(args.model, args.character, args.out, names, force=args.force)
    print(
        f"wrote {done.out} ({done.character}, {len(done.observation_names)} observations, "
        f"{len(done.joint_names)} joints); wrapped vs source max error {done.error_rad:.2g} rad"
    )
    if done.not_deployable:
        print(
            f"note: `sim2real deploy` cannot build {', '.join(done.not_deployable)} from the "
            "servos (it builds qpos:/qvel: entries); `sim2real evaluate` runs it",
            file=sys.stderr,
        )
    return 0
