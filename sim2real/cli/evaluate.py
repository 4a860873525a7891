"""``sim2real evaluate`` and ``sim2real characters``: a policy in simulation; what ships."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sim2real.cli.options import (
    TERRAIN_HELP,
    SubParsers,
    add_json,
    add_servo_params,
    add_threads,
    non_negative_int,
    positive_float,
    positive_int,
)
from sim2real.errors import ConfigError


def register(sub: SubParsers) -> None:
    """Add ``evaluate`` to the CLI's subcommands."""
    evaluate = sub.add_parser(
        "evaluate",
        help="run a policy (JSON or ONNX) and report the distance travelled and falls",
        description="Run a policy for --trials held-out episodes and report distances [m], "
        "falls and the time each trial lasted. Each trial starts from the home keyframe "
        "with small joint noise and, where the character's task.toml says so ([evaluate] "
        "heading_deg, lean_deg, speed), a random heading, lean and start speed; on a "
        "terrain other than flat each trial gets its own ground. --passive runs the same "
        "character with every joint held at its home angle: the baseline. Effort: the "
        "hottest servo's mean squared load (force / stall torque)^2; for a character with "
        "a bundled rig, the temperature that servo settles at (firmware_notes/thermal.md). "
        "A set of trials is a sample: the mean distance comes with its standard error and "
        "the trials without a fall with their 95 % (Wilson) interval; two sets of 20 can "
        "differ by chance as much as two policies do.",
    )
    evaluate.add_argument(
        "policy",
        help="a policy.json, or an ONNX policy (`sim2real export`'s or `sim2real "
        "wrap-onnx`'s); with --passive, a character name such as cyclist also works",
    )
    evaluate.add_argument(
        "--passive",
        action="store_true",
        help="hold every joint at its home angle instead of running the policy's controller",
    )
    evaluate.add_argument("--terrain", default="flat", help=TERRAIN_HELP)
    evaluate.add_argument("--trials", type=positive_int, default=5, help="episodes (default 5)")
    evaluate.add_argument(
        "--seed",
        type=non_negative_int,
        default=1000,
        help="seed of the trials' noise and terrains (default 1000: "
        "not a terrain seed used in training)",
    )
    evaluate.add_argument(
        "--seconds",
        type=positive_float,
        default=None,
        help="episode length [s] (default: the task's, e.g. 10 s for the spider)",
    )
    add_threads(evaluate)
    add_servo_params(
        evaluate,
        "a servo-parameter file (TOML [servo]: kp_scale, kv_scale, damping_scale, "
        "friction_scale, latency_s), e.g. the rig's fit from `sim2real sysid`: every trial's "
        "servos differ from the model as it says",
    )
    add_json(evaluate)
    evaluate.set_defaults(run=run_evaluate)


def register_characters(sub: SubParsers) -> None:
    """Add ``characters`` to the CLI's subcommands."""
    characters = sub.add_parser("characters", help="list the bundled characters and terrains")
    characters.set_defaults(run=run_characters)


def print_evaluation(summary: dict, as_json: bool) -> None:
    """An evaluation summary as one line, or as JSON."""
    if as_json:
        print(json.dumps(summary))
        return
    print(
        f"{summary['character']} on {summary['terrain']}, {summary['trials']} trials of "
        f"{summary['seconds']:g} s: distance mean {summary['distance_mean_m']:.3f} m "
        f"(min {summary['distance_min_m']:.3f}, max {summary['distance_max_m']:.3f}"
        + _standard_error_text(summary)
        + f"), falls {summary['falls']}, diverged {summary['diverged']}, "
        + _trials_up_text(summary)
        + f"mean time {summary['time_mean_s']:.1f} s ({summary['controller']})"
        + _effort_text(summary)
    )


def _standard_error_text(summary: dict) -> str:
    """``, standard error E`` of the mean distance, or nothing for one trial."""
    se = summary.get("distance_se_m")
    return "" if not se else f", standard error {se:.3f}"


def _trials_up_text(summary: dict) -> str:
    """``trials without a fall K/N (95 % interval L-H %), `` or nothing."""
    if "trials_up" not in summary:
        return ""
    low, high = summary["trials_up_interval"]
    return (
        f"trials without a fall {summary['trials_up']}/{summary['trials']} "
        f"(95 % interval {100 * low:.0f}-{100 * high:.0f} %), "
    )


def _effort_text(summary: dict) -> str:
    """``; effort E (hottest servo settles at T degC)``, or nothing without an effort."""
    effort = summary.get("effort_mean")
    if effort is None:
        return ""
    text = f"; effort {effort:.3f}"
    if "steady_temperature_c" in summary:
        steady = summary["steady_temperature_c"]
        where = "never settles" if steady is None else f"settles at {steady:.0f} degC"
        text += f" (hottest servo {where})"
    return text


def run_evaluate(args: argparse.Namespace) -> int:
    """Run ``evaluate``; exit status."""
    from sim2real.sim.evaluate import evaluate_policy

    folder = Path(args.policy)
    if not args.passive and folder.is_dir():
        inside = folder / "policy.json"
        what = f"pass {inside}" if inside.is_file() else "give a policy.json"
        raise ConfigError(
            f"{folder}: is a directory, not a policy file; {what}, or add --passive to run "
            "a character folder's passive baseline"
        )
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
    print_evaluation(evaluation.summary(), args.json)
    _note_trained_servos(args)
    return 0


def _note_trained_servos(args: argparse.Namespace) -> None:
    """On stderr: the servos a policy was trained on, when it was evaluated on others."""
    if args.passive or not str(args.policy).endswith(".json"):
        return
    from sim2real.policy.policy_file import load_policy

    trained = load_policy(Path(args.policy)).provenance.get("servo_params")
    if not isinstance(trained, dict) or args.servo_params is not None:
        return
    print(
        f"note: this policy was trained on the servos of {trained.get('file')} "
        f"({trained.get('servo')}); add --servo-params {trained.get('file')} to evaluate "
        "it on them",
        file=sys.stderr,
    )


def run_characters(args: argparse.Namespace) -> int:
    """Run ``characters``; exit status."""
    from sim2real.characters import available_characters
    from sim2real.sim.terrain import terrain_names

    print("characters:", ", ".join(available_characters()))
    print("terrains:", ", ".join(terrain_names()))
    return 0
