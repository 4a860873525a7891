"""``sim2real adapt``: deploy log -> sysid -> fine-tuned policy -> ONNX, for one rig."""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

from sim2real.cli.options import (
    SubParsers,
    add_json,
    add_rig,
    add_threads,
    non_negative_float,
    non_negative_int,
    positive_float,
    positive_int,
)
from sim2real.controllers.fdc import ADAPT_AMPLITUDE_LIMIT
from sim2real.errors import ConfigError


def register(sub: SubParsers) -> None:
    """Add ``adapt`` to the CLI's subcommands."""
    adapt = sub.add_parser(
        "adapt",
        help="adapt a policy to a rig from its deploy log: sysid, fine-tune, export",
        description="The loop a rig owner runs after a first walk with `sim2real deploy --log`: "
        "fit the servo model to the log (sysid, with uncertainties), fine-tune the policy "
        "on the fitted servos (annealing from its parameters with a cool schedule, on copies "
        "spread around the fit), export it to ONNX, and evaluate the old and the new policy "
        "on nominal and on fitted servos. Writes DIR/servo_fit.toml, DIR/policy.json, "
        "DIR/policy.onnx, DIR/adapt.json and DIR/adapt.png (plus DIR/sysid/ and DIR/anneal/). "
        "Ctrl-C saves the fine-tune's checkpoint; the same command again continues.",
    )
    adapt.add_argument("--log", type=Path, required=True, help="telemetry CSV of a deploy run")
    adapt.add_argument(
        "--policy",
        type=Path,
        required=True,
        help="the policy.json to fine-tune: the one that ran in the log, or a faster one "
        "(the fit reads only the log; e.g. log a first walk with the cool "
        "models/spider/policy_rig.json, adapt models/spider/policy.json)",
    )
    add_rig(adapt, "rig file the log was taken on (default: the bundled hardware/spider_rig.toml)")
    adapt.add_argument("--out", type=Path, required=True, help="directory for the results")
    adapt.add_argument(
        "--iterations",
        type=positive_int,
        default=2000,
        help="fine-tune iterations (default 2000: about 6 minutes on 2 cores, on the task's "
        "[randomize] fit_copies copies around the fit); the schedule cools from --t-initial "
        "to the task's t_final in them",
    )
    adapt.add_argument(
        "--sysid-iterations",
        type=positive_int,
        default=200,
        help="the fit's annealing iterations before its refinement (default 200, as "
        "`sim2real sysid`)",
    )
    adapt.add_argument(
        "--t-initial",
        type=positive_float,
        default=0.2,
        help="the fine-tune's start temperature (default 0.2: refines the gait, keeps it)",
    )
    adapt.add_argument(
        "--no-randomize",
        action="store_true",
        help="fine-tune on the fitted servos only, not on copies spread around the fit",
    )
    adapt.add_argument(
        "--amplitude-limit",
        type=positive_float,
        default=ADAPT_AMPLITUDE_LIMIT,
        metavar="F",
        help="the fine-tune's largest FDC amplitude of each harmonic, as a fraction of its "
        f"joint's range (default {ADAPT_AMPLITUDE_LIMIT}; the task anneals with 0.5): room "
        "for a squarer wave that swings a soft or laggy servo farther (`anneal "
        "--amplitude-limit`); ignored for other controllers",
    )
    adapt.add_argument(
        "--effort-penalty",
        type=non_negative_float,
        default=None,
        help="fitness lost per unit of each servo's mean squared load above --effort-free "
        "(default: the task's [fitness] effort_penalty); higher trades speed for cooler servos",
    )
    adapt.add_argument(
        "--effort-free",
        type=non_negative_float,
        default=None,
        help="effort that costs nothing (default: the task's [fitness] effort_free)",
    )
    adapt.add_argument("--seed", type=non_negative_int, default=0, help="random seed (default 0)")
    adapt.add_argument(
        "--trials", type=positive_int, default=10, help="evaluation trials (default 10)"
    )
    adapt.add_argument(
        "--eval-seed", type=non_negative_int, default=1000, help="evaluation seed (default 1000)"
    )
    adapt.add_argument(
        "--force",
        action="store_true",
        help="start over in an --out that holds an adapt run (its files go; others stay)",
    )
    add_threads(adapt)
    adapt.add_argument("--quiet", action="store_true", help="no progress bars")
    add_json(adapt, "print the report (adapt.json) as JSON")
    adapt.set_defaults(run=run_adapt)


def run_adapt(args: argparse.Namespace) -> int:
    """Run ``adapt``; exit status (128 + signal when stopped)."""
    from tqdm import tqdm

    from sim2real.anneal.adapt import STAGES, AdaptSettings, adapt, check_settings, clear_run
    from sim2real.anneal.interrupt import StopRequest, install_stop
    from sim2real.policy.policy_file import load_policy
    from sim2real.rig import default_rig_path, load_rig
    from sim2real.sysid import load_telemetry

    rig_path = args.rig or default_rig_path()
    load_rig(rig_path)  # bad inputs fail before --out exists
    load_telemetry(args.log)
    load_policy(args.policy)
    out: Path = args.out
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a directory; choose another --out")
    settings = AdaptSettings(
        log=args.log,
        policy=args.policy,
        rig=rig_path,
        out=out,
        iterations=args.iterations,
        sysid_iterations=args.sysid_iterations,
        seed=args.seed,
        t_initial=args.t_initial,
        randomize=not args.no_randomize,
        amplitude_limit=args.amplitude_limit,
        effort_penalty=args.effort_penalty,
        effort_free=args.effort_free,
        eval_trials=args.trials,
        eval_seed=args.eval_seed,
        threads=args.threads,
        command=shlex.join(["sim2real", *args.argv]),
    )
    check_settings(settings)  # before --force removes anything
    if args.force and out.is_dir():
        clear_run(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"--out {out}: cannot create it ({exc.strerror})") from exc
    stop = StopRequest()  # a stop abandons the fit, or saves the fine-tune's checkpoint
    restore = install_stop(stop, out / "anneal")
    stages = tqdm(
        total=len(STAGES), desc="adapt", unit="stage", disable=args.quiet, file=sys.stderr
    )

    def on_stage(name: str) -> None:
        stages.update(STAGES.index(name) - stages.n)
        stages.set_postfix_str(name)

    try:
        result = adapt(
            settings, progress=not args.quiet, stop=stop, on_stage=on_stage, plot=_plotter()
        )
    finally:
        restore()
        stages.close()
    if result.stopped_by is not None:
        print(
            f"stopped by {result.stopped_by}; what is done is saved in {out} (a finished fit, "
            "the fine-tune's checkpoint); run the same command again to continue"
        )
        return stop.exit_status or 130
    report = result.report
    if args.json:
        print(json.dumps(report))
        return 0
    d = report["distance_m"]
    print(
        f"original policy: {d['original']['nominal']:.2f} m on nominal servos, "
        f"{d['original']['fitted']:.2f} m on the fitted ones; adapted: "
        f"{d['adapted']['nominal']:.2f} m nominal, {d['adapted']['fitted']:.2f} m fitted "
        f"({100 * report['kept_on_fitted']['adapted']:.0f} % of the original's nominal); "
        f"{report['wall_seconds']:.0f} s; wrote {out}/ (policy.json, policy.onnx, "
        "servo_fit.toml, adapt.json)"
    )
    return 0


def _plotter() -> Any:
    """viz's adapt plot, or None (and a note) when matplotlib is missing."""
    try:
        from sim2real.viz.adapt_plot import plot_adapt
    except ImportError:
        print("adapt.png skipped: pip install 'sim2real[viz]'", file=sys.stderr)
        return None
    return plot_adapt
