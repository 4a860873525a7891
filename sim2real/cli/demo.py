"""``sim2real demo``: the quick start (``sim2real.demo``), printed stage by stage."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import Any

from sim2real.cli.anneal import print_run
from sim2real.cli.evaluate import print_evaluation
from sim2real.cli.options import SubParsers, default_candidates, non_negative_int, positive_int
from sim2real.demo import DRY_RUN_SECONDS, run_demo


def register(sub: SubParsers) -> None:
    """Add ``demo`` to the CLI's subcommands."""
    demo = sub.add_parser(
        "demo",
        help="the quick start: anneal a spider, export it, dry-run it on virtual servos",
        description="Anneal the spider for 1000 iterations with a schedule compressed to fit "
        "them (about a minute on 2 cores) and write policy.json and anneal.png; evaluate it in "
        "simulation; export it to ONNX; dry-run it through the deploy loop on a virtual servo "
        "chain moving a MuJoCo spider; print both distances side by side.",
    )
    demo.add_argument(
        "--out",
        type=Path,
        default=Path("runs/demo"),
        help="run directory (default runs/demo; replaced if it holds a demo)",
    )
    demo.add_argument(
        "--iterations", type=positive_int, default=1000, help="iterations (default 1000)"
    )
    demo.add_argument("--seed", type=non_negative_int, default=7, help="seed (default 7)")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    demo.set_defaults(run=run_demo_command)


def run_demo_command(args: argparse.Namespace) -> int:
    """Run ``demo``; exit status (1 if the dry-run stopped on a fault)."""

    out: Path = args.out
    simulated: dict[str, Any] = {}

    def on_stage(stage: str, data: Any) -> None:
        if stage == "command":
            print(f"demo: {shlex.join(data)}", file=sys.stderr)
        elif stage == "annealed":
            print_run(data)
        elif stage == "simulated":
            simulated.update(data)
            print("the demo policy in simulation:")
            print_evaluation(data, False)
        elif stage == "exported":
            onnx_path, error = data
            print(f"exported {onnx_path} (onnxruntime vs numpy: {error:.1g} rad)")
        elif stage == "dry-run":
            print(
                "dry-run: the ONNX policy through the deploy loop, dynamixel_sdk and a virtual "
                f"servo chain moving a MuJoCo spider ({DRY_RUN_SECONDS:g} s of real time)...",
                flush=True,
            )
        elif stage == "dry-run-done":
            _print_dry_run(simulated, data, out)

    result = run_demo(
        out,
        args.iterations,
        args.seed,
        candidates=default_candidates(),
        progress=not args.quiet,
        on_stage=on_stage,
    )
    if result.shipped is not None:
        print("the shipped policy (full schedule), in simulation:")
        print_evaluation(result.shipped, False)
    return 0 if result.ok else 1


def _print_dry_run(simulated: dict[str, Any], dry: dict[str, Any], out: Path) -> None:
    print(f"{'':28s}{'simulation':>12s}{'dry-run':>12s}")
    print(
        f"{f'distance in {DRY_RUN_SECONDS:g} s [m]':28s}{simulated['distance_mean_m']:12.3f}"
        f"{dry.get('distance_m', float('nan')):12.3f}"
    )
    print(
        f"dry-run: {dry['cycles']} cycles at 50 Hz, {dry['overruns']} overruns, period p99 "
        f"{dry['period_p99_ms']:.1f} ms, torque off verified: {dry['torque_off_verified']}; "
        f"telemetry in {out / 'dry_run.csv'}"
    )
