"""``sim2real anneal`` and ``sim2real plot``: learn a controller, redraw its annealing plot."""

from __future__ import annotations

import argparse
import os
import shlex
from pathlib import Path
from typing import TYPE_CHECKING

from sim2real.cli.anneal_checks import check_optimizer_flags, check_task_overrides
from sim2real.cli.anneal_fine_tune import add_fine_tune_flags, check_fine_tune_inputs
from sim2real.cli.options import (
    SubParsers,
    add_threads,
    default_candidates,
    flag_given,
    int_at_least,
    non_negative_int,
    positive_float,
    positive_int,
)
from sim2real.errors import ConfigError

if TYPE_CHECKING:
    from sim2real.anneal.interrupt import StopRequest
    from sim2real.anneal.run import RunSummary


def register(sub: SubParsers) -> None:
    """Add ``anneal`` to the CLI's subcommands."""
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
        "settings come from there; --threads may change: the results do not depend on it)",
    )
    add_anneal_flags(anneal)
    anneal.set_defaults(run=run_anneal_command)


def register_plot(sub: SubParsers) -> None:
    """Add ``plot`` to the CLI's subcommands."""
    plot = sub.add_parser("plot", help="(re)draw DIR/anneal.png from DIR/anneal.csv")
    plot.add_argument("run_dir", type=Path, help="a run directory")
    plot.set_defaults(run=run_plot)


def add_anneal_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--iterations",
        type=positive_int,
        default=None,
        help="stop after N iterations (default: the whole schedule, until T "
        "reaches --t-final: 34,536 iterations for the spider)",
    )
    parser.add_argument(
        "--seed",
        type=non_negative_int,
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
        type=positive_float,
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
        type=non_negative_int,
        default=0,
        help="layout seed of a rough or obstacle terrain (default 0)",
    )
    parser.add_argument(
        "--randomize",
        action="store_true",
        help="domain randomization: evaluate every candidate on the task.toml's [randomize] "
        "copies (masses, ground friction, servo kp, kv, joint damping and friction, command "
        "latency, terrain seeds) and score them as its score key says; with --servo-params "
        "FIT whose file has an [uncertainty] table (sysid's servo_fit.toml), the servo ranges "
        "are centred on the fit and as wide as its uncertainty ([randomize] fit_sigmas)",
    )
    parser.add_argument(
        "--copies",
        type=positive_int,
        default=None,
        metavar="N",
        help="with --randomize: ride N randomized copies instead of [randomize] copies (with "
        "terrain_seeds = true, the bump layouts of seeds 0 to N-1): more copies, less "
        "overfitting to the training layouts, slower generations",
    )
    parser.add_argument(
        "--control-dt",
        type=positive_float,
        default=None,
        metavar="S",
        help="control period [s] instead of task.toml's [control] control_dt, a multiple of "
        "its sim_dt (e.g. 0.01: 100 Hz); the policy records it and runs at it everywhere",
    )
    add_fine_tune_flags(parser)
    sched = parser.add_argument_group("schedule (defaults from task.toml [anneal])")
    sched.add_argument("--t-initial", type=positive_float, help="start temperature (1.0)")
    sched.add_argument("--t-final", type=positive_float, help="final temperature (0.001)")
    sched.add_argument(
        "--rate", type=positive_float, help="T is multiplied by this each iteration (0.9998)"
    )
    sched.add_argument(
        "--moves", type=positive_int, help="parameters perturbed per iteration, M (4)"
    )
    sched.add_argument(
        "--fitness-scale",
        type=positive_float,
        help="s in the acceptance probability exp(delta / (T s)) (0.05 m)",
    )
    opt = parser.add_argument_group("optimizer")
    opt.add_argument(
        "--optimizer",
        choices=("anneal", "adaptive", "cma"),
        default="anneal",
        help="anneal: the paper's simulated annealing (default); adaptive: the same chain "
        "(or --chains) and schedule with each parameter group's step size adapted to hold a "
        "25 %% acceptance (Corana et al. 1987; `sim2real bench optimizers` compares them); cma: "
        "CMA-ES, the usual "
        "baseline (pip install 'sim2real[cma]'), from the same start, sigma0 a quarter of "
        "each bound's width, phases wrapped. With cma, --iterations counts generations of "
        "--popsize candidates (default: as many candidates as the schedule has iterations, "
        "ceil(34,536 / 16) = 2,159 generations for the spider), plus one for the start; "
        "pycma's own stopping rules may end it sooner. The schedule flags and --chains are "
        "the annealer's and are refused with cma",
    )
    opt.add_argument(
        "--popsize",
        type=int_at_least(2),
        default=16,
        help="with --optimizer cma: candidates per generation, simulated together (16)",
    )
    opt.add_argument(
        "--sigma0",
        type=positive_float,
        default=None,
        metavar="F",
        help="with --optimizer cma: the initial step size, a fraction of each bound's width "
        "(default 0.25); smaller, e.g. 0.03, to refine the policy given by --init instead of "
        "scattering the first generations far from it",
    )
    opt.add_argument(
        "--step-floor",
        type=positive_float,
        default=None,
        metavar="F",
        help="with --optimizer adaptive: the smallest factor a group's step may shrink to, "
        "times the paper's step (default 0.02; 1.0: the steps only grow, never below the "
        "paper's, which a long run needs: at the full schedule the steps sank to the floor "
        "and the chain stalled)",
    )
    par = parser.add_argument_group("parallel annealing (the paper's future work)")
    par.add_argument(
        "--chains",
        type=positive_int,
        default=1,
        help="K chains in lockstep, their K candidates simulated together each iteration "
        "(default 1: the paper's single chain); --iterations then counts per chain",
    )
    par.add_argument(
        "--scheme",
        choices=("independent", "tempering", "batch"),
        default="independent",
        help="independent: every --exchange-every iterations all chains adopt the best state "
        "found; tempering: chains run at temperatures up to --ladder times the schedule's "
        "and neighbours swap states by the Metropolis rule; batch: one chain trying K "
        "candidates per iteration from one shared state, the best of them put to the "
        "Metropolis test (default independent)",
    )
    par.add_argument(
        "--exchange-every",
        type=positive_int,
        default=1,
        help="iterations between adoptions or swaps (default 1: every iteration)",
    )
    par.add_argument(
        "--ladder",
        type=positive_float,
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
        type=positive_int,
        default=default_candidates(),
        help="candidates simulated at once, assuming the earlier ones are "
        f"rejected (default {default_candidates()}: CPUs, at most 4)",
    )
    add_threads(perf)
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
        type=positive_int,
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
        type=int_at_least(0),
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
        type=positive_int,
        default=500,
        help="iterations between --live refreshes (500)",
    )
    parser.add_argument(
        "--save-every",
        type=positive_int,
        default=500,
        help="iterations between checkpoints (policy.json, checkpoint.json) (500)",
    )
    parser.add_argument(
        "--save-every-seconds",
        type=positive_float,
        default=60.0,
        metavar="S",
        help="a checkpoint also every S seconds of wall time (60), so a killed run loses "
        "at most that much",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run_anneal_command(args: argparse.Namespace) -> int:
    """Run ``anneal`` (``args.argv``: the command line, recorded in the policy); exit status.

    Ctrl-C, SIGTERM and SIGHUP stop the run after the iteration in flight, with its files
    saved (anneal/interrupt.py); the status is then 128 + the signal's number.
    """
    from sim2real.anneal.interrupt import StopRequest, install_stop

    stop = StopRequest()
    named = (
        Path("runs") / f"{Path(args.character).name}-seed{args.seed}" if args.character else None
    )
    restore = install_stop(stop, args.resume or args.out or named or Path("runs"))
    try:
        return _anneal(args, stop)
    finally:
        restore()


def _anneal(args: argparse.Namespace, stop: StopRequest) -> int:
    argv = args.argv
    if (args.live is not None or args.visual == "web") and not os.environ.get("DISPLAY"):
        os.environ.setdefault("MUJOCO_GL", "egl")  # clips render offscreen: before mujoco loads
    from sim2real.anneal.run import resume_anneal, run_anneal
    from sim2real.anneal.settings import AnnealSettings, prepare_out_dir
    from sim2real.characters import character_dir
    from sim2real.sim.terrain import check_terrain
    from sim2real.viz.run_observers import build_observers

    if args.resume is not None:
        if args.character is not None:
            raise ConfigError(
                f"--resume takes the character and settings from DIR; drop {args.character!r}"
            )
        given = flag_given(argv, "--threads")
        summary = resume_anneal(
            args.resume,
            not args.quiet,
            observer_factory=build_observers,
            stop=stop,
            threads=args.threads if given else None,
        )
        return print_run(summary, stop)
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
    check_optimizer_flags(args)
    check_task_overrides(args)
    check_fine_tune_inputs(args)  # bad files fail before --out exists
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
        save_every_seconds=args.save_every_seconds,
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
        servo_params=None if args.servo_params is None else str(args.servo_params),
        init_policy=None if args.init is None else str(args.init),
        effort_penalty=args.effort_penalty,
        effort_free=args.effort_free,
        anneal_frequency=args.anneal_frequency,
        amplitude_limit=args.amplitude_limit,
        optimizer=args.optimizer,
        popsize=args.popsize,
        step_floor=args.step_floor,
        sigma0=args.sigma0,
        copies=args.copies,
        control_dt=args.control_dt,
        command=shlex.join(["sim2real", *argv]),
    )
    return print_run(
        run_anneal(settings, not args.quiet, observers=build_observers(settings), stop=stop), stop
    )


def print_run(run: RunSummary, stop: StopRequest | None = None) -> int:
    """One line: the best fitness, the iterations and what was written; the exit status."""
    result = run.result
    if run.stopped_by is not None:
        print(
            f"stopped by {run.stopped_by} after {result.iterations} iterations "
            f"(best fitness {result.fbest:.4f}); wrote {run.out / 'policy.json'} (best so far) "
            f"and {run.out / 'checkpoint.json'}; continue with "
            f"`sim2real anneal --resume {shlex.quote(str(run.out))}`"
        )
        return stop.exit_status if stop is not None and stop.exit_status else 130
    print(
        f"best fitness {result.fbest:.4f} (iteration 0: {run.initial_fitness:.4f}) after "
        f"{result.iterations} iterations, {result.evaluations} candidates ({run.diverged} "
        f"episodes diverged), {run.wall_seconds:.0f} s; wrote {run.out / 'policy.json'}, "
        f"{run.out / 'anneal.csv'}, {run.out / 'anneal.png'}"
        + (f"; the viewer animated {run.animated} candidates" if run.animated else "")
    )
    return 0


def run_plot(args: argparse.Namespace) -> int:
    """Run ``plot``; exit status."""
    try:
        from sim2real.viz.plots import plot_anneal
    except ImportError as exc:
        raise ConfigError("plotting needs matplotlib: pip install 'sim2real[viz]'") from exc
    plot_anneal(args.run_dir / "anneal.csv", args.run_dir / "anneal.png")
    print(f"wrote {args.run_dir / 'anneal.png'}")
    return 0
