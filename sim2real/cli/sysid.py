"""``sim2real sysid`` and ``sim2real compare``: the servo model against a rig's telemetry."""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
from pathlib import Path
from typing import Any

from sim2real.cli.options import (
    SubParsers,
    add_json,
    add_rig,
    add_servo_params,
    add_threads,
    no_empty_out_left,
)
from sim2real.errors import ConfigError


def register(sub: SubParsers) -> None:
    """Add ``sysid`` and ``compare`` to the CLI's subcommands."""
    sysid = sub.add_parser(
        "sysid",
        help="fit the servo model (kp, kv, damping, friction, latency) to a deploy run's telemetry",
        description="Replay the targets of a `sim2real deploy --log` run on the rig's character "
        "in MuJoCo, anneal the servo deviation (kp, kv, damping and friction scales, latency) "
        "that makes the simulated joint angles match the logged ones (each residual weighed "
        "by how well the log knows it: a slow joint's more than a fast one's, whose error is "
        "mostly the sample instant's), refine it by least "
        "squares and give each value an uncertainty (value +- half-width). Writes "
        "servo_fit.toml (a servo-parameter file for evaluate/emulate --servo-params), "
        "servo_fit.xml (an MJCF default class with the fitted values), sysid.json, sysid.csv "
        "and compare.png into --out, and reports the replay RMSE before and after.",
    )
    sysid.add_argument("--log", type=Path, required=True, help="telemetry CSV of a deploy run")
    _add_rig_flags(sysid)
    sysid.add_argument(
        "--out",
        type=Path,
        default=None,
        help="directory for the results (default: <log>_sysid next to the log)",
    )
    sysid.add_argument(
        "--iterations",
        type=int,
        default=200,
        help="annealing iterations, half coarse, half fine, before the least-squares "
        "refinement (default 200: a few minutes)",
    )
    sysid.add_argument(
        "--refine",
        type=int,
        default=8,
        help="Levenberg-Marquardt iterations after the annealing (default 8; 0: none, and "
        "no uncertainty)",
    )
    sysid.add_argument("--seed", type=int, default=0, help="the fit's random seed (default 0)")
    sysid.add_argument(
        "--class-name",
        default="servo",
        help="name of the MJCF default class in servo_fit.xml (default servo)",
    )
    sysid.add_argument("--quiet", action="store_true", help="no progress bar")
    add_json(sysid, "print the report as JSON")
    sysid.set_defaults(run=run_sysid)

    compare = sub.add_parser(
        "compare",
        help="plot measured against simulated joint angles of a deploy run, per joint",
        description="Replay a `sim2real deploy --log` run on the rig's character with the "
        "nominal servo model (and with --servo-params FILE, e.g. sysid's servo_fit.toml) and "
        "plot the logged joint angles against the simulated ones, one panel per joint; "
        "prints the RMSE of each.",
    )
    compare.add_argument("telemetry", type=Path, help="telemetry CSV of a deploy run")
    _add_rig_flags(compare)
    add_servo_params(
        compare,
        "also replay with these servo parameters (TOML [servo], e.g. servo_fit.toml)",
    )
    compare.add_argument(
        "--out",
        type=Path,
        default=None,
        help="PNG to write (default: <telemetry>_compare.png next to it)",
    )
    compare.add_argument(
        "--seconds",
        type=float,
        default=4.0,
        help="plot the first X s of the run (default 4; 0: all of it); RMSEs use all of it",
    )
    add_json(compare, "print the RMSEs as JSON")
    compare.set_defaults(run=run_compare)


def _add_rig_flags(parser: argparse.ArgumentParser) -> None:
    add_rig(
        parser, "rig file the run was logged on (default: the bundled hardware/spider_rig.toml)"
    )
    parser.add_argument(
        "--terrain", default="flat", help="the ground the run was on (default flat)"
    )
    add_threads(parser)


def _setup(log: Path, args: argparse.Namespace, n_sims: int) -> tuple[Any, Any]:
    """(rig, replay of ``log`` on the rig's character for up to ``n_sims`` deviations)."""
    from sim2real.rig import default_rig_path, load_rig
    from sim2real.sim.character import load_character
    from sim2real.sim.terrain import check_terrain
    from sim2real.sysid import Replay, load_telemetry

    check_terrain(args.terrain)
    rig = load_rig(args.rig or default_rig_path())
    telemetry = load_telemetry(log)
    character = load_character(rig.character, args.terrain)
    return rig, Replay(character, telemetry, n_sims, args.threads)


def run_sysid(args: argparse.Namespace) -> int:
    """Run ``sysid``; returns the exit status."""
    if args.iterations < 2:
        raise ConfigError(f"--iterations {args.iterations}: needs at least 2")
    if args.refine < 0:
        raise ConfigError(f"--refine {args.refine}: needs 0 or more")
    out = args.out or args.log.with_name(args.log.stem + "_sysid")
    rig, replay = _setup(args.log, args, n_sims=8)  # bad inputs fail before --out exists
    with no_empty_out_left(out):
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ConfigError(f"--out {out}: cannot create it ({exc.strerror})") from exc
        return _fit_into(out, rig, replay, args)


def _fit_into(out: Path, rig: Any, replay: Any, args: argparse.Namespace) -> int:
    """The fit of ``run_sysid``, its files written into ``out``; the exit status."""
    from dataclasses import asdict

    from tqdm import tqdm

    from sim2real.sim.servo import ServoDeviation
    from sim2real.sysid import fit, write_fit, write_report

    bar = tqdm(total=args.iterations, desc="sysid", unit="it", disable=args.quiet, file=sys.stderr)

    def progress(iteration: int, best_rmse: float) -> None:
        bar.update(iteration - bar.n)
        bar.set_postfix_str(f"rmse {math.degrees(best_rmse):.3f} deg")

    result = fit(
        replay,
        iterations=args.iterations,
        seed=args.seed,
        on_iteration=progress,
        refinement=args.refine,
        on_stage=lambda stage: bar.set_description(f"sysid: {stage}"),
    )
    bar.close()
    command = shlex.join(["sim2real", *args.argv])
    report = write_fit(out, result, replay, rig, args.class_name, command)
    png = _try_compare_plot(
        replay, {"nominal": ServoDeviation(), "fitted": result.fitted}, out / "compare.png"
    )
    if png is not None:
        report["files"].append(str(png))
    write_report(out, report)
    for key, value in asdict(result.fitted).items():
        if key != "latency_s" and not 0.25 + 1e-9 < value < 4.0 - 1e-9:
            print(
                f"warning: {key} {value:.3f} is at the search's bound (0.25..4): this log "
                "does not identify it; check the log's overruns and skipped cycles",
                file=sys.stderr,
            )
    if args.json:
        print(json.dumps(report))
    else:
        f, u = result.fitted, result.uncertainty
        scales = ", ".join(
            f"{name} x{getattr(f, key):.3f} ± {getattr(u, key):.3f}"
            for name, key in (
                ("kp", "kp_scale"),
                ("kv", "kv_scale"),
                ("damping", "damping_scale"),
                ("friction", "friction_scale"),
            )
        )
        if result.profile is not None:
            low, high = result.profile.friction_interval()
            scales += f" (friction x{low:.2f}..x{high:.2f} replays alike)"
        print(
            f"replay RMSE {report['rmse_before_deg']:.3f} deg (nominal servo model) -> "
            f"{report['rmse_after_deg']:.3f} deg (fitted), {100 * report['rmse_reduction']:.0f} % "
            f"less; {scales}, latency {1000 * f.latency_s:.1f} ± {1000 * u.latency_s:.1f} ms "
            f"({result.evaluations} replays, {result.seconds:.0f} s); wrote {out}/"
        )
    return 0


def run_compare(args: argparse.Namespace) -> int:
    """Run ``compare``; returns the exit status."""
    from sim2real.sim.servo import ServoDeviation, load_servo_params

    deviations = {"nominal": ServoDeviation()}
    if args.servo_params is not None:
        deviations[args.servo_params.stem] = load_servo_params(args.servo_params)
    _, replay = _setup(args.telemetry, args, n_sims=len(deviations))
    out = args.out or args.telemetry.with_name(args.telemetry.stem + "_compare.png")
    rmse = replay.rmse(list(deviations.values()), weighted=False)
    png = _try_compare_plot(replay, deviations, out, args.seconds or None)
    report = {
        "telemetry": str(args.telemetry),
        "rmse_deg": {k: math.degrees(float(v)) for k, v in zip(deviations, rmse, strict=True)},
        "plot": None if png is None else str(png),
    }
    if args.json:
        print(json.dumps(report))
    else:
        for label, value in report["rmse_deg"].items():
            print(f"{label}: replay RMSE {value:.3f} deg")
        if png is not None:
            print(f"wrote {png}")
    return 0


def _try_compare_plot(
    replay: Any, deviations: dict, png: Path, seconds: float | None = 4.0
) -> Path | None:
    """Plot the replay of each deviation against the telemetry (None: no matplotlib)."""
    try:
        from sim2real.viz.compare_plot import plot_compare
    except ImportError:
        print(
            f"{png.name} skipped: matplotlib is not installed (pip install 'sim2real[viz]')",
            file=sys.stderr,
        )
        return None
    positions = replay.positions(list(deviations.values()))
    tel = replay.telemetry
    simulated = {label: positions[i] for i, label in enumerate(deviations)}
    plot_compare(
        tel.t,
        tel.joint_names,
        tel.positions,
        simulated,
        png,
        f"{tel.path.name}: measured vs simulated joint angles",
        seconds,
    )
    return png
