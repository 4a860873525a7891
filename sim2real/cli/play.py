"""``sim2real play``: a policy in the viewer with the mouse, or rendered offscreen to MP4."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from sim2real.cli.options import (
    TERRAIN_HELP,
    SubParsers,
    non_negative_int,
    positive_float,
    positive_int,
)
from sim2real.errors import ConfigError


def register(sub: SubParsers) -> None:
    """Add ``play`` to the CLI's subcommands."""
    play = sub.add_parser(
        "play",
        help="play a policy back in the viewer (drag the character with the mouse) or to MP4",
        description="Real-time playback with the controller in the loop. In the viewer: "
        "double-click a body, then Ctrl + right-drag to push it or Ctrl + left-drag to turn "
        "it; Backspace resets, P pauses, T changes terrain, N draws a new terrain seed. "
        "--record renders offscreen instead (no display needed; set MUJOCO_GL=egl).",
    )
    play.add_argument("policy", type=Path, help="a policy.json")
    play.add_argument("--terrain", default="flat", help=TERRAIN_HELP)
    play.add_argument("--seed", type=non_negative_int, default=0, help="terrain seed (0)")
    play.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="OUT.mp4",
        help="write an MP4 instead of opening a window",
    )
    play.add_argument(
        "--seconds",
        type=positive_float,
        default=None,
        help="length of the recording (default 10 s) or of the viewer session",
    )
    play.add_argument(
        "--fps",
        type=positive_float,
        default=30.0,
        help="--record's frames per second, about (default 30: a frame every few control "
        "steps; the simulation steps at the policy's control rate whatever it is; at most "
        "one frame a control step)",
    )
    play.add_argument(
        "--size",
        type=positive_int,
        nargs=2,
        default=(640, 480),
        metavar=("W", "H"),
        help="video size in pixels (640 480)",
    )

    play.set_defaults(run=run_play)


def run_play(args: argparse.Namespace) -> int:
    """Run ``play``; exit status."""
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
            total=playback.frame_count(seconds, args.fps),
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
                fps=args.fps,
            )
        except ImportError as exc:
            raise ConfigError("video needs the viz extra: pip install 'sim2real[viz]'") from exc
        finally:
            bar.close()
        frame_dt = playback.frame_period(args.fps)
        print(
            f"wrote {args.record}: {frames} frames at {1.0 / frame_dt:.3g} fps, "
            f"{frames * frame_dt:g} s"
        )
        return 0
    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        raise ConfigError(
            "no display for the viewer; use --record OUT.mp4 (with MUJOCO_GL=egl), "
            "or run under Xvfb: xvfb-run sim2real play ..."
        )
    playback.view(args.seconds)
    return 0
