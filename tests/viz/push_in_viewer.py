"""Run under Xvfb by test_playback.py: play the spider in the viewer, push it sideways
through the viewer's perturbation (what Ctrl + right-drag does), screenshot the window.

Usage: python push_in_viewer.py SCREENSHOT.png XVFB_FBDIR; prints one JSON line.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import imageio.v2 as imageio
import mujoco
import numpy as np

from sim2real.viz.playback import Playback

PUSH_START_S, PUSH_END_S, END_S = 1.0, 2.0, 3.5
PULL_M = 0.4  # the drag point is held this far to the spider's left (world +y)


def read_xwd(path: Path) -> np.ndarray:
    """The RGB image (H, W, 3) of Xvfb's memory-mapped screen (XWD, 32 bits per pixel)."""
    raw = path.read_bytes()
    header = np.frombuffer(raw[:100], dtype=">u4")
    header_size, width, height = int(header[0]), int(header[4]), int(header[5])
    bits_per_pixel, bytes_per_line, ncolors = int(header[11]), int(header[12]), int(header[19])
    assert bits_per_pixel == 32, bits_per_pixel
    start = header_size + 12 * ncolors
    pixels = np.frombuffer(raw[start : start + bytes_per_line * height], dtype=np.uint8)
    pixels = pixels.reshape(height, bytes_per_line // 4, 4)[:, :width]
    return pixels[..., [2, 1, 0]].copy()  # BGRX -> RGB


def main() -> None:
    screenshot, fbdir = Path(sys.argv[1]), Path(sys.argv[2])
    playback = Playback(Path("models/spider/policy.json"))
    torso = playback.character.scene.root_body_id
    log: dict = {"frames": 0, "max_force_n": 0.0, "ctrl_changes_after_push": 0}
    last_ctrl = np.zeros(playback.model.nu)
    scene = mujoco.MjvScene(playback.model, maxgeom=1000)

    def on_frame(viewer, pb: Playback) -> None:
        t = pb.policy_time
        log["frames"] += 1
        pert = viewer.perturb
        if PUSH_START_S <= t < PUSH_END_S:
            if not pert.active:
                # what a double-click on the torso and a Ctrl + right-drag set up
                pert.select = torso
                pert.active = int(mujoco.mjtPertBit.mjPERT_TRANSLATE)
                mujoco.mjv_updateScene(
                    pb.model,
                    pb.data,
                    viewer.opt,
                    None,
                    viewer.cam,
                    mujoco.mjtCatBit.mjCAT_ALL,
                    scene,
                )
                mujoco.mjv_initPerturb(pb.model, pb.data, scene, pert)
                log["start_xyz"] = pb.data.xpos[torso].tolist()
                # the mouse is held still, PULL_M to the left of where the drag began
                pert.refselpos[:] = pb.data.xpos[torso] + [0.0, PULL_M, 0.0]
            log["max_force_n"] = max(
                log["max_force_n"], float(np.abs(pb.data.xfrc_applied[torso, :3]).max())
            )
            if "screenshot" not in log and t >= 0.5 * (PUSH_START_S + PUSH_END_S):
                imageio.imwrite(screenshot, read_xwd(fbdir / "Xvfb_screen0"))
                log["screenshot"] = str(screenshot)
        elif t >= PUSH_END_S and pert.active:
            pert.active = 0
            log["end_xyz"] = pb.data.xpos[torso].tolist()
        elif t >= PUSH_END_S:
            log["ctrl_changes_after_push"] += int(not np.allclose(pb.data.ctrl, last_ctrl))
            log["final_xyz"] = pb.data.xpos[torso].tolist()
        if t >= END_S:
            pb.request = ("quit", None)
        last_ctrl[:] = pb.data.ctrl
        log["policy_time_s"] = t

    playback.view(seconds=120.0, on_frame=on_frame)
    print(json.dumps(log))


if __name__ == "__main__":
    main()
