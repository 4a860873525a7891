"""``sim2real bench``: simulation, annealing and bus speed on this machine, beside raw MuJoCo;
``sim2real bench optimizers``: the optimizers side by side at one budget of episodes."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sim2real.cli.options import (
    SubParsers,
    add_json,
    add_threads,
    int_at_least,
    non_negative_int,
    positive_float,
    positive_int,
)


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
    register_optimizers(bench.add_subparsers(dest="bench_command", metavar="{optimizers}"))


def register_optimizers(sub: SubParsers) -> None:
    """Add ``bench optimizers`` (nothing imported: the deploy runtime builds this parser
    without MuJoCo)."""
    opt = sub.add_parser(
        "optimizers",
        help="the optimizers side by side at one budget of episodes",
        description="Run each optimizer on a character at the same budget of episodes, on the "
        "same engine (local threads), episode length, training starts and threads, and report "
        "each seed's best training fitness, their mean, the episodes actually simulated (the "
        "start's and thrown-away look-ahead candidates included) and the wall seconds. "
        "anneal: one chain, no look-ahead, its rate chosen so the schedule ends at the budget; "
        "anneal-lookahead: the same with up to 4 candidates at once (the budget ends before "
        "its schedule does); chains8: 8 independent chains, schedule ending at the budget; "
        "cma: CMA-ES (pip install 'sim2real[cma]'), popsize 16, sigma0 a quarter of each "
        "bound, whole generations; cma-sigma0.1: sigma0 a tenth (-bounded-phases: the "
        "phases boxed, not wrapped); adaptive: the one chain with step sizes per parameter "
        "group adapted to a 25 % acceptance (adaptive-0.4: 40 %; -floor1: never below the "
        "paper's steps, `anneal --optimizer adaptive --step-floor 1`); "
        "adaptive-floor1-lookahead: that chain with anneal's default look-ahead (one "
        "candidate per core: the best fitness at equal episodes, measured on 2 cores within "
        "1 % of CMA-ES's wall time); adaptive-floor1-lookahead4: 4 candidates at once "
        "(--candidates 4: CMA-ES's wall time on 2 cores); "
        "chains8-adaptive-floor1: 8 such chains in lockstep; batch8-adaptive-floor1: "
        "--scheme batch, one chain trying 8 candidates per iteration. With a cma* variant "
        "among them, the report also gives the strongest one's mean best as the reference "
        "and, per optimizer and seed, the episodes and wall seconds its best took to reach "
        "it (to_reference). Ctrl-C stops after the batch in flight and reports the runs so "
        "far.",
    )
    opt.add_argument("--character", default="spider", help="the character (default spider)")
    opt.add_argument(
        "--episodes",
        type=int_at_least(2),
        default=4000,
        help="episodes per run (4000); a candidate rides [anneal] episodes_per_candidate",
    )
    opt.add_argument(
        "--episode-seconds", type=positive_float, default=2.0, help="episode length [s] (2)"
    )
    opt.add_argument(
        "--seeds", type=non_negative_int, nargs="+", default=[1, 2, 3], help="seeds (1 2 3)"
    )
    opt.add_argument(
        "--optimizers",
        nargs="+",
        default=None,
        metavar="NAME",
        help="which to run (default: all of bench_optimizers.OPTIMIZERS: anneal, "
        "anneal-lookahead, chains8, cma, cma-sigma0.1, ...); an unknown name lists them",
    )
    add_threads(opt)
    add_json(
        opt,
        'print {"results": {NAME: {"best", "mean", "episodes", "seconds", "to_reference"}}, '
        '"reference": {"optimizer", "fitness"}} (the reference keys with a cma* run)',
    )
    opt.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="DIR",
        help="write DIR/optimizers.png (best fitness against episodes, seeds shaded) and "
        "DIR/optimizers.json (the report and every run's trace)",
    )
    opt.set_defaults(run=run_optimizers_command)


def run_optimizers_command(args: argparse.Namespace) -> int:
    """Run ``bench optimizers``; exit status (128 + the signal's number when stopped)."""
    from sim2real.bench_optimizers import OPTIMIZERS, bench_optimizers
    from sim2real.characters import character_dir
    from sim2real.deploy.stop import StopRequest
    from sim2real.errors import ConfigError

    character_dir(args.character)
    unknown = [name for name in args.optimizers or [] if name not in OPTIMIZERS]
    if unknown:
        raise ConfigError(f"--optimizers {', '.join(unknown)}: valid: {', '.join(OPTIMIZERS)}")
    if "cma" in (args.optimizers or OPTIMIZERS):
        from sim2real.optim.cmaes import import_cma

        import_cma()
    stop = StopRequest()
    restore = stop.install()  # a signal ends the batch in flight, then the report
    try:
        report, traces = bench_optimizers(
            args.character,
            args.episodes,
            args.episode_seconds,
            tuple(args.seeds),
            args.threads,
            args.optimizers,
            progress=lambda line: print(f"bench optimizers: {line}", file=sys.stderr, flush=True),
            should_stop=lambda: stop.requested,
        )
    finally:
        restore()
    if args.out is not None and traces:
        _write_out(args, report, traces)
    if args.json:
        print(json.dumps(report))
    else:
        _print_table(report)
    if stop.requested:
        print(f"bench optimizers: stopped by {stop.signal_name}", file=sys.stderr)
        return stop.exit_status or 130
    return 0


def _write_out(args: argparse.Namespace, report: dict, traces: dict) -> None:
    """DIR/optimizers.json (the report and every run's trace) and DIR/optimizers.png."""
    from sim2real.bench_optimizers import plot_optimizers

    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    runs = {
        name: [
            {"episodes": r.episodes, "best": r.best, "seconds": r.seconds, "at": r.seconds_at}
            for r in rs
        ]
        for name, rs in traces.items()
    }
    (out / "optimizers.json").write_text(json.dumps({**report, "traces": runs}) + "\n")
    title = f"{args.character}, {args.episode_seconds:g} s episodes, seeds " + " ".join(
        str(s) for s in args.seeds
    )
    plot_optimizers(traces, out / "optimizers.png", title)
    print(f"bench optimizers: wrote {out / 'optimizers.png'}", file=sys.stderr)


def _print_table(report: dict) -> None:
    reference = report.get("reference")
    print(
        f"{'optimizer':<28} {'episodes':>13} {'mean best':>10} {'wall s':>12} "
        f"{'to ref s':>12}  best per seed"
    )
    for name, r in report["results"].items():
        episodes = f"{min(r['episodes']):,}-{max(r['episodes']):,}"
        seconds = f"{min(r['seconds']):.0f}-{max(r['seconds']):.0f}"
        to_ref = "-"
        if "to_reference" in r:
            times = r["to_reference"]["seconds"]
            reached = [t for t in times if t is not None]
            to_ref = f"{len(reached)}/{len(times)}"
            if reached:
                to_ref += f" {min(reached):.0f}-{max(reached):.0f}"
        best = " / ".join(f"{b:.3f}" for b in r["best"])
        print(f"{name:<28} {episodes:>13} {r['mean']:>10.4f} {seconds:>12} {to_ref:>12}  {best}")
    if reference is not None:
        print(
            f"to ref s: seeds whose best reached {reference['optimizer']}'s mean best "
            f"({reference['fitness']:.4f}), and the wall seconds it took them"
        )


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
