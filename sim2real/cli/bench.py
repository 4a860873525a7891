"""``sim2real bench``: simulation, annealing and bus speed on this machine, beside raw MuJoCo."""

from __future__ import annotations

import argparse
import json
import sys

from sim2real.cli.options import SubParsers, add_json, positive_float, positive_int


def register(sub: SubParsers) -> None:
    """Add ``bench`` to the CLI's subcommands."""
    bench = sub.add_parser(
        "bench",
        help="measure simulation, annealing and bus speed on this machine",
        description="For each character: raw MuJoCo stepping (mujoco.batch, zero controls) "
        "beside sim2real's episodes with the controller in the loop, at the same number of "
        "simulations and threads; their ratio; scaling from 1 thread to all; annealing "
        "iterations per second. Then the deploy loop's write-all + read-all cycle through "
        "dynamixel_sdk against the virtual servo chain with wire timing, beside the limit "
        "the rig's baud rate sets. Takes a minute or two.",
    )
    add_json(bench)
    bench.add_argument(
        "--models", nargs="+", default=None, metavar="NAME", help="characters (default: all)"
    )
    bench.add_argument("--nsim", type=positive_int, default=16, help="simulations per batch (16)")
    bench.add_argument(
        "--threads", type=positive_int, default=None, help="threads (default: all CPUs)"
    )
    bench.add_argument("--seconds", type=positive_float, default=4.0, help="episode length [s] (4)")
    bench.add_argument(
        "--iterations", type=positive_int, default=60, help="annealing iterations timed (60)"
    )
    bench.add_argument("--no-bus", action="store_true", help="skip the bus measurement")

    bench.set_defaults(run=run_bench_command)


def run_bench_command(args: argparse.Namespace) -> int:
    """Run ``bench``; exit status."""
    from sim2real.bench import run_bench
    from sim2real.characters import character_dir

    for name in args.models or []:
        character_dir(name)
    report = run_bench(
        args.models,
        args.nsim,
        args.threads,
        args.seconds,
        args.iterations,
        bus=not args.no_bus,
        progress=None if args.json else lambda name: print(f"bench: {name}...", file=sys.stderr),
    )
    if args.json:
        print(json.dumps(report))
        return 0
    machine = report["machine"]
    print(f"{machine['cpus']} CPUs, {machine['threads']} threads")
    print(
        f"{'model':<12} {'raw steps/s':>12} {'eval steps/s':>13} {'ratio':>6} "
        f"{'1 -> N threads':>16} {'anneal it/s':>12}"
    )
    for name, m in report["models"].items():
        scaling = m["threads"]
        speedup = scaling[max(scaling, key=int)] / scaling["1"]
        print(
            f"{name:<12} {m['raw_steps_per_s']:>12,.0f} {m['eval_steps_per_s']:>13,.0f} "
            f"{m['ratio']:>6.2f} {speedup:>15.2f}x {m['anneal_iterations_per_s']:>12.1f}"
        )
    if "bus" in report:
        bus = report["bus"]
        print(
            f"bus: {bus['rate_hz']:.0f} cycles/s through dynamixel_sdk on the virtual chain "
            f"({bus['servos']} servos, {bus['baud']} baud, wire timing); the wire's limit "
            f"{bus['bus_limit_hz']:.0f} Hz ({100 * bus['fraction_of_limit']:.0f}%); cycle "
            f"p99 {bus['cycle_p99_ms']:.2f} ms; retries {bus['retries']}, failed "
            f"{bus['failures']}"
        )
    return 0
