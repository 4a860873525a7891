"""``sim2real anneal``'s flags for training on a rig: its servos, effort, a start policy.

``add_fine_tune_flags`` adds --servo-params, --effort-penalty, --effort-free,
--anneal-frequency, --amplitude-limit and --init; ``check_fine_tune_inputs`` reads the
files they name once, so that a bad one is refused (exit 2) before the run's folder
exists.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sim2real.cli.options import non_negative_float, positive_float


def add_fine_tune_flags(parser: argparse.ArgumentParser) -> None:
    """Add the rig flags to ``anneal``'s parser."""
    parser.add_argument(
        "--servo-params",
        type=Path,
        default=None,
        metavar="FILE",
        help="train on servos that differ from the servo model as this servo-parameter "
        "file says (TOML [servo], e.g. sysid's servo_fit.toml: a policy for that rig); "
        "recorded in the policy's provenance",
    )
    parser.add_argument(
        "--effort-penalty",
        type=non_negative_float,
        default=None,
        metavar="W",
        help="fitness lost [m] per unit of each servo's mean squared load above --effort-free "
        "(torque over stall torque, squared: what heats the motor), summed over the servos; "
        "replaces the task.toml's [fitness] effort_penalty (spider: 0, off). 20 with "
        "--effort-free 0.3 made models/spider/policy_rig.json, whose servos stay below 65 degC "
        "for five minutes (firmware_notes/thermal.md)",
    )
    parser.add_argument(
        "--effort-free",
        type=non_negative_float,
        default=None,
        metavar="E",
        help="effort that costs nothing: only each servo's mean squared load above E is "
        "penalised (replaces [fitness] effort_free, 0); e.g. 0.3 with --effort-penalty 20 "
        "holds a gait near E without pushing it towards standing still",
    )
    parser.add_argument(
        "--anneal-frequency",
        action="store_true",
        help="anneal the spider's (FDC's) base frequency too, within the task's "
        "frequency_range_hz, as [controller] anneal_frequency = true would: a gait retimed "
        "to slower or laggier servos; the policy records it and runs on the task as it is "
        "(on issue 18's laggy rig D2 a fine-tune moved 1.5 to 1.56 Hz and gained nothing)",
    )
    parser.add_argument(
        "--amplitude-limit",
        type=positive_float,
        default=None,
        metavar="F",
        help="the spider's (FDC's) largest amplitude of each harmonic, as a fraction of its "
        "joint's range (replaces [controller] amplitude_limit, 0.5; at most 2): above 0.5 the "
        "sines may sum past the range, which clips them into a squarer wave that swings a "
        "soft or laggy servo farther; the policy records it. `sim2real adapt` fine-tunes "
        "with 1.0",
    )
    parser.add_argument(
        "--init",
        type=Path,
        default=None,
        metavar="POLICY",
        help="start from this policy.json's parameters instead of the controller's initial "
        "draw: fine-tuning; pair it with a cool schedule (e.g. --t-initial 0.05) so the "
        "gait is refined rather than forgotten; a policy made at another control period "
        "(--control-dt) is taken as a start for this run's",
    )


def check_fine_tune_inputs(args: argparse.Namespace) -> None:
    """Read --servo-params and --init once, so that a bad file is refused up front."""
    from sim2real.anneal.settings import controller_overrides, initial_policy_params, servo_fit
    from sim2real.sim.character import load_character

    servo_fit(args.servo_params)
    overrides = controller_overrides(args.anneal_frequency, args.amplitude_limit)
    character = load_character(args.character, controller_overrides=overrides)
    if args.init is not None:
        initial_policy_params(character, args.init)
