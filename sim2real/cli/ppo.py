"""``sim2real ppo``: train an MLP policy by proximal policy optimization, from a policy
file or afresh."""

from __future__ import annotations

import argparse
import math
import shlex
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sim2real.cli.options import (
    TERRAIN_HELP,
    SubParsers,
    add_threads,
    flag_given,
    flags_given,
    int_at_least,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
)
from sim2real.errors import ConfigError

if TYPE_CHECKING:
    from sim2real.rl.settings import PpoSettings


def _unit_interval(text: str) -> float:
    value = positive_float(text)
    if value >= 1.0:
        raise argparse.ArgumentTypeError(f"must be below 1, got {value}")
    return value


def register(sub: SubParsers) -> None:
    """Add ``ppo`` to the CLI's subcommands."""
    ppo = sub.add_parser(
        "ppo",
        allow_abbrev=False,  # a resume refuses run flags by their full names
        help="train an MLP policy (snowboarder, cyclist) by PPO on many layouts",
        description="Proximal policy optimization of a policy.json's network, or of a "
        "fresh one (name the character; --hidden, --observe-joints, --observe, "
        "--loop-dofs and --control-dt shape it): many "
        "simulations at once, each on its own terrain layout, the network's outputs "
        "sampled around its mean; reward the path [m] plus --alive [m/s] for every second "
        "up, so a fall costs the ride it ends. Every --checkpoint-every iterations it "
        "writes DIR/policy.json (the network's mean), scores it on validation layouts "
        "used nowhere in training (evaluate's --trials/--seed) into DIR/ppo.csv and "
        "DIR/ppo.png, and saves "
        "DIR/checkpoint.npz; `--resume DIR` goes on exactly as a run never stopped "
        "(with --iterations M: on to M). "
        "Ctrl-C, SIGTERM or SIGHUP abandon the iteration in flight and keep the last "
        "checkpoint (exit 130/143/129). Needs no extra packages (numpy).",
    )
    ppo.add_argument(
        "policy",
        nargs="?",
        type=Path,
        help="the MLP policy.json to start from, or a character (snowboarder, cyclist, or a "
        "model folder) to train a fresh network of its task's kind",
    )
    ppo.add_argument("--out", type=Path, help="the run's folder (required unless --resume)")
    ppo.add_argument("--resume", type=Path, metavar="DIR", help="go on with the run in DIR")
    ppo.add_argument(
        "--terrain", default="rough", help=f"{TERRAIN_HELP} (default rough: the bump field)"
    )
    ppo.add_argument(
        "--layouts",
        type=positive_int,
        default=64,
        help="simulations stepped together, simulation k on layout k of the terrain (default 64)",
    )
    ppo.add_argument(
        "--iterations",
        type=positive_int,
        default=500,
        help="PPO iterations, each --steps control steps of every simulation (default 500: "
        "about 25 minutes for the snowboarder on 2 cores)",
    )
    ppo.add_argument(
        "--steps", type=positive_int, default=128, help="control steps per iteration (128)"
    )
    ppo.add_argument("--seed", type=int, default=0, help="random seed (starts, sampling, critic)")
    ppo.add_argument(
        "--alive",
        type=non_negative_float,
        default=8.0,
        metavar="M_PER_S",
        help="reward for staying up, in metres per second up (default 8: a second up is "
        "worth 8 m of path)",
    )
    ppo.add_argument(
        "--speed-cap",
        type=positive_float,
        metavar="M_PER_S",
        help="the path counts toward the reward only up to this speed, and what a step "
        "travels beyond it counts against it (the path's reward peaks at this speed; "
        "default: no cap, all of the path counts)",
    )
    ppo.add_argument(
        "--penalize",
        nargs="+",
        action="extend",
        metavar="NAME:WEIGHT",
        help="each control step's reward loses WEIGHT [m/s per the feature's unit squared] "
        "times the square of the task's feature NAME: shaping toward a posture, e.g. "
        "`--penalize edge:30 head_across:300` (30 m/s at 1 rad of edge, 3 m/s with the "
        "head 0.1 m off the board's centre line; default none)",
    )
    ppo.add_argument(
        "--start-speed",
        type=non_negative_float,
        nargs=2,
        metavar=("LOW", "HIGH"),
        help="the training episodes' start speeds [m/s], drawn uniformly (default: the "
        "task's [evaluate] speed, 2 4 for the snowboarder, or the home keyframe's where it "
        "sets none; validation keeps those). With 2 12 the speeds a ride reaches late are "
        "sampled as often as its early ones",
    )
    ppo.add_argument(
        "--gamma",
        type=_unit_interval,
        default=0.997,
        help="discount per control step (default 0.997: about 3 s at 100 Hz)",
    )
    ppo.add_argument(
        "--std",
        type=positive_float,
        default=0.3,
        help="initial sampling standard deviation of the network's pre-tanh outputs (0.3)",
    )
    ppo.add_argument(
        "--lr", type=positive_float, default=5e-4, help="the actor's Adam step size (5e-4)"
    )
    ppo.add_argument(
        "--warmup",
        type=non_negative_int,
        default=30,
        help="iterations that train the critic alone before the policy moves (30)",
    )
    ppo.add_argument(
        "--widen",
        type=non_negative_int,
        default=0,
        help="hidden units to add to a one-hidden-layer network (their output weights "
        "start at 0, so the policy starts unchanged; default 0)",
    )
    ppo.add_argument(
        "--hidden",
        type=positive_int,
        nargs="+",
        metavar="N",
        help="a fresh network's hidden layer sizes (default: the task's, e.g. 4)",
    )
    ppo.add_argument(
        "--observe-joints",
        action="store_true",
        help="a fresh network also reads every actuated joint's angle (scaled by its half "
        "range) and rate (by 5 rad/s), after the task's inputs",
    )
    ppo.add_argument(
        "--observe",
        nargs="+",
        action="extend",
        metavar="NAME:SCALE",
        help="a fresh network's further inputs, each a feature the task offers divided by "
        "SCALE, after the task's (and --observe-joints') inputs, none of which it may "
        "repeat: e.g. the snowboarder's servo torques, `--observe L_knee_force:400 "
        "R_knee_force:400` [N m] (its scene.xml's <actuatorfrc> sensors; a task's "
        "features: models/<name>/README.md, or a wrong name's error lists them)",
    )
    ppo.add_argument(
        "--loop-dofs",
        action="store_true",
        help="a fresh network's outputs drive the degrees of freedom the model's closed "
        "loops leave its servos instead of each servo: the snowboarder's four leg servos "
        "move a loop of two (crouch and sway) through the front binding's weld, and targets "
        "off those two only squeeze it; the policy file is an ordinary one",
    )
    ppo.add_argument(
        "--control-dt",
        type=positive_float,
        metavar="SECONDS",
        help="a fresh network's control period [s] (default: the task's; the policy "
        "records it and runs at it)",
    )
    ppo.add_argument(
        "--critic-joints",
        action="store_true",
        help="the critic also reads every joint's angle and rate (default: the policy's "
        "inputs only)",
    )
    ppo.add_argument(
        "--checkpoint-every",
        type=positive_int,
        default=25,
        help="iterations between checkpoints and validations (25)",
    )
    ppo.add_argument(
        "--average-from",
        type=non_negative_int,
        metavar="ITERATION",
        help="from the checkpoint at this iteration on, also keep the mean of the "
        "checkpoints' networks (weight averaging: at a plateau it wanders less than any "
        "one of them), written as DIR/policy_mean.json and validated beside policy.json "
        "(ppo.csv's mean_* columns); the run itself is unchanged (default: no mean)",
    )
    ppo.add_argument(
        "--validate-trials",
        type=int_at_least(1),
        default=40,
        help="validation layouts (evaluate --trials; default 40)",
    )
    ppo.add_argument(
        "--validate-seed",
        type=int,
        default=20000,
        help="first validation layout (evaluate --seed; default 20000)",
    )
    ppo.add_argument(
        "--episode-seconds",
        type=positive_float,
        default=None,
        help="training episodes' length [s] (default: the task's; validation rides that)",
    )
    add_threads(ppo)
    ppo.add_argument("--quiet", action="store_true", help="a line per checkpoint only")
    ppo.set_defaults(run=run_ppo_command)


def run_ppo_command(args: argparse.Namespace) -> int:
    """Run ``ppo``; exit status (128 + the signal's number when stopped by one)."""
    from sim2real.anneal.interrupt import StopRequest, install_stop
    from sim2real.rl.run import MEAN_POLICY, run_ppo
    from sim2real.rl.settings import PpoSettings
    from sim2real.sim.terrain import check_terrain

    if args.resume is not None:
        settings, state = _resumed(args)
        out = args.resume
    else:
        if args.policy is None or args.out is None:
            raise ConfigError(
                "name the policy to fine-tune or the character to train afresh, and --out "
                "DIR (e.g. `sim2real ppo models/snowboarder/policy.json --out runs/ppo`), or "
                "--resume DIR"
            )
        if any((args.out / name).exists() for name in ("checkpoint.npz", "checkpoint.json")):
            raise ConfigError(
                f"{args.out} holds a run already; --resume {args.out} goes on with it, or "
                "choose another --out"
            )
        check_terrain(args.terrain)
        init = _init(args)
        settings = PpoSettings(
            init=init,
            out=str(args.out),
            terrain=args.terrain,
            layouts=args.layouts,
            iterations=args.iterations,
            steps=args.steps,
            seed=args.seed,
            alive=args.alive,
            speed_cap=args.speed_cap,
            penalize=_pairs("--penalize", args.penalize, "WEIGHT", "edge:30"),
            start_speed=_start_speed(args.start_speed),
            gamma=args.gamma,
            std=args.std,
            lr_actor=args.lr,
            warmup=args.warmup,
            widen=args.widen,
            critic_joints=args.critic_joints,
            checkpoint_every=args.checkpoint_every,
            validate_trials=args.validate_trials,
            validate_seed=args.validate_seed,
            threads=args.threads,
            seconds=args.episode_seconds,
            hidden=None if args.hidden is None else tuple(args.hidden),
            observe_joints=args.observe_joints,
            observe=_pairs("--observe", args.observe, "SCALE", "L_knee_force:400"),
            loop_dofs=args.loop_dofs,
            control_dt=args.control_dt,
            average_from=args.average_from,
            command="sim2real " + shlex.join(args.argv),
        )
        state = None
        out = args.out
    stop = StopRequest()
    restore = install_stop(
        stop, out, "abandoning the iteration in flight; the last checkpoint stands in"
    )
    try:
        summary = run_ppo(settings, stop, state, each_iteration=not args.quiet, on_checkpoint=_plot)
    finally:
        restore()
    if summary.stopped:
        print(
            f"stopped; the checkpoint of iteration {summary.iterations} stands: "
            f"`sim2real ppo --resume {out}` goes on from there"
        )
        return stop.exit_status or 130
    print(
        f"{out}/policy.json: {summary.iterations} iterations; validation "
        f"{summary.validation_distance_m or 0.0:.1f} m, {summary.validation_up} of "
        f"{settings.validate_trials} without a fall"
    )
    if settings.average_from is not None and (Path(out) / MEAN_POLICY).is_file():
        print(f"{out}/{MEAN_POLICY}: the mean of the checkpoints' networks (ppo.csv's mean_*)")
    return 0


def _pairs(
    flag: str, given: list[str] | None, label: str, example: str
) -> tuple[tuple[str, float], ...]:
    """``FLAG NAME:VALUE ...`` as (name, value) pairs with positive values, checked (the
    names are checked against the task's features when the run starts)."""
    pairs = []
    for item in given or ():
        name, sep, text = item.rpartition(":")
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not sep or not name or not (math.isfinite(value) and value > 0.0):
            raise ConfigError(
                f"{flag} {item}: give NAME:{label} with a positive {label}, e.g. {flag} {example}"
            )
        pairs.append((name, value))
    return tuple(pairs)


def _start_speed(given: list[float] | None) -> tuple[float, float] | None:
    """``--start-speed LOW HIGH`` as (low, high) [m/s], checked; None when not given."""
    if given is None:
        return None
    low, high = given
    if low > high:
        raise ConfigError(f"--start-speed {low:g} {high:g}: LOW is above HIGH; give LOW HIGH")
    return (low, high)


#: flags that shape a fresh network (a policy file brings its own)
FRESH_FLAGS = ("--hidden", "--observe-joints", "--observe", "--loop-dofs", "--control-dt")


def _init(args: argparse.Namespace) -> str:
    """What the run starts from: a policy file's absolute path (a resume may run from
    another folder), or a character, checked, for a fresh network."""
    from sim2real.characters import character_dir
    from sim2real.rl.learner import is_policy_file

    policy = args.policy
    if is_policy_file(str(policy)):
        if not policy.is_file():
            raise ConfigError(f"{policy}: no such policy file")
        given = flags_given(args.argv, FRESH_FLAGS)
        if given:
            raise ConfigError(
                f"{', '.join(given)} shape a fresh network; {policy} brings its own (name "
                "the character instead, e.g. `sim2real ppo snowboarder --hidden 64`, or use "
                "--widen to add hidden units to this one)"
            )
        return str(policy.resolve())
    if str(policy).endswith(".onnx"):
        raise ConfigError(
            f"{policy}: an ONNX file holds no trainable parameters; start from its "
            "policy.json, or name the character to train a fresh network"
        )
    folder = character_dir(policy)  # an unknown name: ConfigError listing the valid ones
    return str(folder) if policy.is_dir() else str(policy)


def _plot(csv_path: Path) -> None:
    """DIR/ppo.png from DIR/ppo.csv."""
    from sim2real.viz.ppo_plot import plot_ppo

    plot_ppo(csv_path, csv_path.with_name("ppo.png"))


#: flags that set up a run: a resume takes them from its checkpoint
RUN_FLAGS = (
    "--out",
    "--terrain",
    "--layouts",
    "--steps",
    "--seed",
    "--alive",
    "--speed-cap",
    "--penalize",
    "--start-speed",
    "--gamma",
    "--std",
    "--lr",
    "--warmup",
    "--widen",
    "--hidden",
    "--observe-joints",
    "--observe",
    "--loop-dofs",
    "--control-dt",
    "--critic-joints",
    "--checkpoint-every",
    "--average-from",
    "--validate-trials",
    "--validate-seed",
    "--episode-seconds",
)


def _resumed(args: argparse.Namespace) -> tuple[PpoSettings, dict[str, Any]]:
    """The settings and state of ``--resume DIR``, with ``--threads`` and, when given,
    ``--iterations`` (more than the checkpoint's: the run goes on to it) from the command
    line; any other run flag is refused."""
    from sim2real.rl.checkpoint import read_checkpoint

    if args.policy is not None:
        raise ConfigError(f"--resume takes the policy and settings from DIR; drop {args.policy}")
    given = flags_given(args.argv, RUN_FLAGS)
    if given:
        raise ConfigError(
            f"--resume takes the run's settings from its checkpoint; drop {', '.join(given)} "
            "(only --iterations, --threads and --quiet go with --resume)"
        )
    settings, state = read_checkpoint(args.resume)
    done = int(state["iteration"])
    if flag_given(args.argv, "--iterations"):
        settings = replace(settings, iterations=args.iterations)
    if settings.iterations <= done:
        raise ConfigError(
            f"the run in {args.resume} has done its {done} iterations; give --iterations "
            f"with more than {done} to go on"
        )
    return replace(settings, threads=args.threads), state  # results do not depend on threads
