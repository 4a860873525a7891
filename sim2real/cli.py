"""The ``sim2real`` command line: argparse subcommands; ``main(argv) -> int``.

Exit status: 0 success, 1 unexpected failure, 2 usage or configuration error
(bad flags, unknown names, malformed files, a policy for another model).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from sim2real import __version__
from sim2real.errors import ConfigError, PolicyMismatchError, Sim2RealError

EXIT_USAGE = 2


def _int_at_least(low: int):
    """An argparse type: an integer >= ``low``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from exc
        if value < low:
            raise argparse.ArgumentTypeError(f"must be >= {low}, got {value}")
        return value

    return parse


_positive_int = _int_at_least(1)
_non_negative_int = _int_at_least(0)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from exc
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def _default_candidates() -> int:
    return max(1, min(os.cpu_count() or 1, 4))


def _add_anneal_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--iterations",
        type=_positive_int,
        default=None,
        help="stop after N iterations (default: the whole schedule, until T "
        "reaches --t-final: 34,536 iterations for the spider)",
    )
    parser.add_argument(
        "--seed",
        type=_non_negative_int,
        default=0,
        help="the run's only source of randomness (default 0)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run directory to create (default runs/<character>-seed<S>); "
        "an existing non-empty one is refused unless --force",
    )
    parser.add_argument(
        "--force", action="store_true", help="write into an existing non-empty --out"
    )
    parser.add_argument(
        "--episode-seconds",
        type=_positive_float,
        default=None,
        help="episode length [s] (default: task.toml, 10 s for the spider)",
    )
    parser.add_argument(
        "--terrain",
        default="flat",
        help="flat, rough, obstacles, slope or rolling (default flat)",
    )
    parser.add_argument(
        "--terrain-seed",
        type=_non_negative_int,
        default=0,
        help="layout seed of a rough or obstacle terrain (default 0)",
    )
    parser.add_argument(
        "--randomize",
        action="store_true",
        help="domain randomization: evaluate every candidate on the task.toml's [randomize] "
        "copies (masses, ground friction, servo kp, joint friction, 0-2 control steps of "
        "latency, terrain seeds) and score their mean",
    )
    sched = parser.add_argument_group("schedule (defaults from task.toml [anneal])")
    sched.add_argument("--t-initial", type=_positive_float, help="start temperature (1.0)")
    sched.add_argument("--t-final", type=_positive_float, help="final temperature (0.001)")
    sched.add_argument(
        "--rate", type=_positive_float, help="T is multiplied by this each iteration (0.9998)"
    )
    sched.add_argument(
        "--moves", type=_positive_int, help="parameters perturbed per iteration, M (4)"
    )
    sched.add_argument(
        "--fitness-scale",
        type=_positive_float,
        help="s in the acceptance probability exp(delta / (T s)) (0.05 m)",
    )
    par = parser.add_argument_group("parallel annealing (the paper's future work)")
    par.add_argument(
        "--chains",
        type=_positive_int,
        default=1,
        help="K chains in lockstep, their K candidates simulated together each iteration "
        "(default 1: the paper's single chain); --iterations then counts per chain",
    )
    par.add_argument(
        "--scheme",
        choices=("independent", "tempering"),
        default="independent",
        help="independent: every --exchange-every iterations all chains adopt the best state "
        "found; tempering: chains run at temperatures up to --ladder times the schedule's "
        "and neighbours swap states by the Metropolis rule (default independent)",
    )
    par.add_argument(
        "--exchange-every",
        type=_positive_int,
        default=1,
        help="iterations between adoptions or swaps (default 1: every iteration)",
    )
    par.add_argument(
        "--ladder",
        type=_positive_float,
        default=10.0,
        help="tempering: the hottest chain's temperature over the coldest's (10)",
    )
    par.add_argument(
        "--engine",
        choices=("local", "ray"),
        default="local",
        help="where candidates are simulated: local threads (default) or Ray workers "
        "(pip install 'sim2real[ray]'); the result is the same",
    )
    par.add_argument(
        "--address",
        default=None,
        help="with --engine ray: a running Ray cluster's address (default: start a local one)",
    )
    perf = parser.add_argument_group("speed (never changes the result)")
    perf.add_argument(
        "--candidates",
        type=_positive_int,
        default=_default_candidates(),
        help="candidates simulated at once, assuming the earlier ones are "
        f"rejected (default {_default_candidates()}: CPUs, at most 4)",
    )
    perf.add_argument(
        "--threads",
        type=_non_negative_int,
        default=0,
        help="MuJoCo worker threads (default 0: all CPUs)",
    )
    parser.add_argument(
        "--visual",
        nargs="?",
        const="window",
        choices=("window", "web"),
        default=None,
        help="visual annealing: 'window' (the default) animates the candidates in the MuJoCo "
        "viewer while the run goes on (closing it does not stop the run); 'web' serves a live "
        "page (plot, status, clip of the best) on --host:--port, for headless machines",
    )
    parser.add_argument(
        "--visual-every",
        type=_positive_int,
        default=10,
        metavar="N",
        help="with --visual: hand the window every N-th candidate (10); it plays the latest "
        "in real time",
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="with --visual web: the interface to serve on (127.0.0.1; "
        "anything else exposes the page to the network)",
    )
    parser.add_argument(
        "--port",
        type=_int_at_least(0),
        default=8765,
        help="with --visual web: the port (8765; 0 picks a free one)",
    )
    parser.add_argument(
        "--live",
        type=Path,
        default=None,
        metavar="DIR",
        help="headless visual annealing: refresh DIR/anneal.png and a 2 s clip of the current "
        "best, DIR/best.mp4, every --live-every iterations",
    )
    parser.add_argument(
        "--live-every",
        type=_positive_int,
        default=500,
        help="iterations between --live refreshes (500)",
    )
    parser.add_argument(
        "--save-every",
        type=_positive_int,
        default=500,
        help="iterations between checkpoints (policy.json, checkpoint.json)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sim2real",
        description="Anneal PD-target locomotion controllers in MuJoCo (the spider of Poyart "
        "2010 and friends), evaluate them, and carry them onto Dynamixel servos.",
    )
    parser.add_argument("--version", action="version", version=f"sim2real {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    anneal = sub.add_parser(
        "anneal",
        help="learn a controller by simulated annealing",
        description="Anneal a character's controller with the schedule of the paper "
        "(section 5). Writes DIR/policy.json (best so far, refreshed as it goes), "
        "DIR/anneal.csv and DIR/anneal.png.",
    )
    anneal.add_argument(
        "character", nargs="?", default=None, help="a bundled character (spider) or a model folder"
    )
    anneal.add_argument(
        "--resume",
        type=Path,
        default=None,
        metavar="DIR",
        help="continue the run in DIR from its checkpoint (its character and "
        "settings come from there)",
    )
    _add_anneal_flags(anneal)

    evaluate = sub.add_parser(
        "evaluate",
        help="run a policy file and report the distance travelled and falls",
        description="Run a policy for --trials held-out episodes and report distances [m], "
        "falls and the time each trial lasted. Each trial starts from the home keyframe "
        "with small joint noise and, where the character's task.toml says so ([evaluate] "
        "heading_deg, lean_deg, speed), a random heading, lean and start speed; on a "
        "terrain other than flat each trial gets its own ground. --passive runs the same "
        "character with every joint held at its home angle: the baseline.",
    )
    evaluate.add_argument(
        "policy",
        help="a policy.json (with --passive, a character name such as cyclist also works)",
    )
    evaluate.add_argument(
        "--passive",
        action="store_true",
        help="hold every joint at its home angle instead of running the policy's controller",
    )
    evaluate.add_argument(
        "--terrain", default="flat", help="flat, rough, obstacles, slope or rolling"
    )
    evaluate.add_argument("--trials", type=_positive_int, default=5, help="episodes (default 5)")
    evaluate.add_argument(
        "--seed",
        type=_non_negative_int,
        default=1000,
        help="seed of the trials' noise and terrains (default 1000: "
        "not a terrain seed used in training)",
    )
    evaluate.add_argument(
        "--seconds",
        type=_positive_float,
        default=None,
        help="episode length [s] (default: the task's, e.g. 10 s for the spider)",
    )
    evaluate.add_argument(
        "--threads",
        type=_non_negative_int,
        default=0,
        help="MuJoCo worker threads (default 0: all CPUs)",
    )
    evaluate.add_argument(
        "--servo-params",
        type=Path,
        default=None,
        metavar="FILE",
        help="a servo-parameter file (TOML [servo]: kp_scale, kv_scale, damping_scale, "
        "friction_scale, latency_s), e.g. the rig's fit from `sim2real sysid`: every trial's "
        "servos differ from the model as it says",
    )
    evaluate.add_argument("--json", action="store_true", help="print one JSON object")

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
        "--iterations", type=_positive_int, default=1000, help="iterations (default 1000)"
    )
    demo.add_argument("--seed", type=_non_negative_int, default=7, help="seed (default 7)")
    demo.add_argument("--quiet", action="store_true", help="no progress bar")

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
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument(
        "--models", nargs="+", default=None, metavar="NAME", help="characters (default: all)"
    )
    bench.add_argument("--nsim", type=_positive_int, default=16, help="simulations per batch (16)")
    bench.add_argument(
        "--threads", type=_positive_int, default=None, help="threads (default: all CPUs)"
    )
    bench.add_argument(
        "--seconds", type=_positive_float, default=4.0, help="episode length [s] (4)"
    )
    bench.add_argument(
        "--iterations", type=_positive_int, default=60, help="annealing iterations timed (60)"
    )
    bench.add_argument("--no-bus", action="store_true", help="skip the bus measurement")

    play = sub.add_parser(
        "play",
        help="play a policy back in the viewer (drag the character with the mouse) or to MP4",
        description="Real-time playback with the controller in the loop. In the viewer: "
        "double-click a body, then Ctrl + right-drag to push it or Ctrl + left-drag to turn "
        "it; Backspace resets, P pauses, T changes terrain, N draws a new terrain seed. "
        "--record renders offscreen instead (no display needed; set MUJOCO_GL=egl).",
    )
    play.add_argument("policy", type=Path, help="a policy.json")
    play.add_argument("--terrain", default="flat", help="flat, rough, obstacles, slope or rolling")
    play.add_argument("--seed", type=_non_negative_int, default=0, help="terrain seed (0)")
    play.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="OUT.mp4",
        help="write an MP4 instead of opening a window",
    )
    play.add_argument(
        "--seconds",
        type=_positive_float,
        default=None,
        help="length of the recording (default 10 s) or of the viewer session",
    )
    play.add_argument(
        "--size",
        type=_positive_int,
        nargs=2,
        default=(640, 480),
        metavar=("W", "H"),
        help="video size in pixels (640 480)",
    )

    plot = sub.add_parser("plot", help="(re)draw DIR/anneal.png from DIR/anneal.csv")
    plot.add_argument("run_dir", type=Path, help="a run directory")

    sub.add_parser("characters", help="list the bundled characters and terrains")

    from sim2real.cli_deploy import add_deploy_parsers
    from sim2real.cli_hw import add_hw_parser
    from sim2real.cli_import import add_import_parser
    from sim2real.cli_sysid import add_sysid_parsers

    add_deploy_parsers(sub)
    add_hw_parser(sub)
    add_import_parser(sub)
    add_sysid_parsers(sub)
    return parser


def _anneal(args: argparse.Namespace, argv: Sequence[str]) -> int:
    if (args.live is not None or args.visual == "web") and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # clips render offscreen: before mujoco loads
    from sim2real.anneal.run import AnnealSettings, prepare_out_dir, resume_anneal, run_anneal
    from sim2real.characters import character_dir
    from sim2real.sim.terrain import check_terrain

    if args.resume is not None:
        if args.character is not None:
            raise ConfigError(
                f"--resume takes the character and settings from DIR; drop {args.character!r}"
            )
        _print_run(resume_anneal(args.resume, progress=not args.quiet))
        return 0
    if args.character is None:
        raise ConfigError("name a character (e.g. `sim2real anneal spider`) or --resume DIR")
    headless = not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY")
    if args.visual == "window" and headless:
        raise ConfigError(
            "--visual needs a display; on a headless machine use --live DIR "
            "(plot and clips refreshed as files), or run under xvfb-run"
        )
    character_dir(args.character)
    check_terrain(args.terrain)
    out = args.out or Path("runs") / f"{Path(args.character).name}-seed{args.seed}"
    prepare_out_dir(out, args.force)
    settings = AnnealSettings(
        character=args.character,
        out=out,
        seed=args.seed,
        iterations=args.iterations,
        episode_seconds=args.episode_seconds,
        terrain=args.terrain,
        terrain_seed=args.terrain_seed,
        t_initial=args.t_initial,
        t_final=args.t_final,
        rate=args.rate,
        moves=args.moves,
        fitness_scale=args.fitness_scale,
        candidates=args.candidates,
        threads=args.threads,
        save_every=args.save_every,
        live_dir=args.live,
        live_every=args.live_every,
        visual=args.visual,
        visual_every=args.visual_every,
        web_host=args.host,
        web_port=args.port,
        chains=args.chains,
        scheme=args.scheme,
        exchange_every=args.exchange_every,
        ladder=args.ladder,
        engine=args.engine,
        ray_address=args.address,
        randomize=args.randomize,
        command=shlex.join(["sim2real", *argv]),
    )
    _print_run(run_anneal(settings, progress=not args.quiet))
    return 0


def _print_run(run) -> None:
    result = run.result
    print(
        f"best fitness {result.fbest:.4f} (iteration 0: {run.initial_fitness:.4f}) after "
        f"{result.iterations} iterations, {result.evaluations} candidates ({run.diverged} "
        f"episodes diverged), {run.wall_seconds:.0f} s; wrote {run.out / 'policy.json'}, "
        f"{run.out / 'anneal.csv'}, {run.out / 'anneal.png'}"
        + (f"; the viewer animated {run.animated} candidates" if run.animated else "")
    )


def _print_evaluation(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary))
        return
    print(
        f"{summary['character']} on {summary['terrain']}, {summary['trials']} trials of "
        f"{summary['seconds']:g} s: distance mean {summary['distance_mean_m']:.3f} m "
        f"(min {summary['distance_min_m']:.3f}, max {summary['distance_max_m']:.3f}), "
        f"falls {summary['falls']}, diverged {summary['diverged']}, "
        f"mean time {summary['time_mean_s']:.1f} s ({summary['controller']})"
    )


def _evaluate(args: argparse.Namespace) -> int:
    from sim2real.sim.evaluate import evaluate_policy

    evaluation = evaluate_policy(
        args.policy,
        args.terrain,
        args.trials,
        args.seed,
        args.seconds,
        args.threads,
        passive=args.passive,
        servo_params=args.servo_params,
    )
    _print_evaluation(evaluation.summary(), args.json)
    return 0


def _demo(args: argparse.Namespace) -> int:
    from sim2real.anneal.run import AnnealSettings, prepare_out_dir, run_anneal
    from sim2real.characters import character_dir
    from sim2real.policy.onnx_export import export_policy
    from sim2real.sim.evaluate import evaluate_policy

    out: Path = args.out
    is_old_demo = (out / "anneal.csv").is_file() or not out.exists()
    prepare_out_dir(out, force=is_old_demo)
    # compress the schedule so that T still falls from 1.0 to 0.001 in the demo's iterations
    rate = 0.001 ** (1.0 / args.iterations)
    command = [
        "sim2real",
        "anneal",
        "spider",
        "--iterations",
        str(args.iterations),
        "--seed",
        str(args.seed),
        "--rate",
        repr(rate),
        "--episode-seconds",
        "4",
        "--out",
        str(out),
    ]
    print(f"demo: {shlex.join(command)}", file=sys.stderr)
    settings = AnnealSettings(
        character="spider",
        out=out,
        seed=args.seed,
        iterations=args.iterations,
        episode_seconds=4.0,
        rate=rate,
        candidates=_default_candidates(),
        command=shlex.join(command),
    )
    _print_run(run_anneal(settings, progress=not args.quiet))
    simulated = evaluate_policy(out / "policy.json", trials=3).summary()
    print("the demo policy in simulation:")
    _print_evaluation(simulated, False)
    onnx_path, error = export_policy(out / "policy.json", out / "policy.onnx", force=True)
    print(f"exported {onnx_path} (onnxruntime vs numpy: {error:.1g} rad)")
    print(
        "dry-run: the ONNX policy through the deploy loop, dynamixel_sdk and a virtual "
        "servo chain moving a MuJoCo spider (10 s of real time)...",
        flush=True,
    )
    dry = _dry_run(onnx_path, out / "dry_run.csv")
    print(f"{'':28s}{'simulation':>12s}{'dry-run':>12s}")
    print(
        f"{'distance in 10 s [m]':28s}{simulated['distance_mean_m']:12.3f}"
        f"{dry.get('distance_m', float('nan')):12.3f}"
    )
    print(
        f"dry-run: {dry['cycles']} cycles at 50 Hz, {dry['overruns']} overruns, period p99 "
        f"{dry['period_p99_ms']:.1f} ms, torque off verified: {dry['torque_off_verified']}; "
        f"telemetry in {out / 'dry_run.csv'}"
    )
    shipped = character_dir("spider") / "policy.json"
    if shipped.is_file():
        print("the shipped policy (full schedule), in simulation:")
        _print_evaluation(evaluate_policy(shipped, trials=3).summary(), False)
    return 0 if dry["ok"] else 1


def _dry_run(onnx_path: Path, log: Path) -> dict:
    """`sim2real deploy --emulator --physics --seconds 10` on ``onnx_path``; its summary."""
    from sim2real.deploy.loop import DeployLoop
    from sim2real.deploy.telemetry import TelemetryWriter
    from sim2real.emulator.process import EmulatorProcess
    from sim2real.hal.dynamixel import DynamixelBus
    from sim2real.policy.onnx_policy import OnnxPolicy
    from sim2real.rig import default_rig_path, load_rig

    rig = load_rig(default_rig_path())
    policy = OnnxPolicy(onnx_path)
    emulator = EmulatorProcess(rig.path, physics=True).start()
    try:
        with DynamixelBus(rig=rig, port_name=emulator.path) as bus:
            telemetry = TelemetryWriter(log, policy.joint_names)
            report = DeployLoop(bus, policy, rig, seconds=10.0, telemetry=telemetry).run()
    finally:
        emulator.stop()
    report.extra["distance_m"] = emulator.summary.get("distance_m", float("nan"))
    return report.summary()


def _play(args: argparse.Namespace) -> int:
    if args.record is not None and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen, before mujoco is imported
    from tqdm import tqdm

    from sim2real.viz.playback import Playback

    if args.record is not None and not args.record.parent.is_dir():
        raise ConfigError(f"--record {args.record}: folder {args.record.parent} does not exist")
    playback = Playback(args.policy, args.terrain, args.seed)
    if args.record is not None:
        seconds = args.seconds or 10.0
        bar = tqdm(
            total=round(seconds / playback.character.config.control_dt),
            unit="frame",
            desc="render",
            file=sys.stderr,
            mininterval=1.0,
        )
        try:
            frames = playback.record(
                args.record,
                seconds,
                *args.size,
                progress=lambda k, n: bar.update(1),
            )
        except ImportError as exc:
            raise ConfigError("video needs the viz extra: pip install 'sim2real[viz]'") from exc
        finally:
            bar.close()
        length = frames * playback.character.config.control_dt
        print(f"wrote {args.record}: {frames} frames, {length:g} s")
        return 0
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise ConfigError(
            "no display for the viewer; use --record OUT.mp4 (with MUJOCO_GL=egl), "
            "or run under Xvfb: xvfb-run sim2real play ..."
        )
    playback.view(args.seconds)
    return 0


def _plot(args: argparse.Namespace) -> int:
    try:
        from sim2real.viz.plots import plot_anneal
    except ImportError as exc:
        raise ConfigError("plotting needs matplotlib: pip install 'sim2real[viz]'") from exc
    plot_anneal(args.run_dir / "anneal.csv", args.run_dir / "anneal.png")
    print(f"wrote {args.run_dir / 'anneal.png'}")
    return 0


def _bench(args: argparse.Namespace) -> int:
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


def _characters() -> int:
    from sim2real.characters import available_characters
    from sim2real.sim.terrain import terrain_names

    print("characters:", ", ".join(available_characters()))
    print("terrains:", ", ".join(terrain_names()))
    return 0


def _export(args: argparse.Namespace) -> int:
    from sim2real.cli_deploy import run_export

    return run_export(args)


def _deploy(args: argparse.Namespace) -> int:
    from sim2real.cli_deploy import run_deploy

    return run_deploy(args)


def _hw(args: argparse.Namespace) -> int:
    from sim2real.cli_hw import run_hw

    return run_hw(args)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI with ``argv`` (default: sys.argv[1:]); returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    commands: dict[str, Callable[[], int]] = {
        "anneal": lambda: _anneal(args, argv),
        "evaluate": lambda: _evaluate(args),
        "demo": lambda: _demo(args),
        "plot": lambda: _plot(args),
        "play": lambda: _play(args),
        "characters": _characters,
        "bench": lambda: _bench(args),
        "export": lambda: _export(args),
        "deploy": lambda: _deploy(args),
        "hw": lambda: _hw(args),
        "import-x3d": lambda: args.run(args),
        "sysid": lambda: args.run(args),
        "compare": lambda: args.run(args),
    }
    try:
        return commands[args.command]()
    except (ConfigError, PolicyMismatchError) as exc:
        print(f"sim2real {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except Sim2RealError as exc:
        print(f"sim2real {args.command}: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"sim2real {args.command}: interrupted", file=sys.stderr)
        return 130


def entry_point() -> None:
    """Console-script entry: ``sys.exit(main())``."""
    try:
        sys.exit(main())
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        sys.exit(0)
