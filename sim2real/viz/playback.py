"""Play a policy back: in the MuJoCo viewer (drag the character with the mouse) or to MP4.

``Playback`` runs one character with its policy in the loop at the control rate.
``view()`` opens the passive viewer and keeps real time; each frame ``sync()``
copies the viewer's mouse perturbation into the simulation (double-click a body,
then Ctrl + right-drag to push it, Ctrl + left-drag to turn it), and the
controller keeps acting. Keys: Backspace resets to the home keyframe, P pauses,
T switches terrain, N draws a new terrain seed. ``record()`` renders offscreen
(set ``MUJOCO_GL=egl`` on a machine without a display) and writes an MP4.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from sim2real.errors import ConfigError
from sim2real.policy.policy_file import load_policy
from sim2real.sim.character import Character, load_policy_character, policy_params
from sim2real.sim.terrain import check_terrain, terrain_names
from sim2real.tasks.base import SimState

#: how long the viewer's render thread needs to close its window [s]
VIEWER_TEARDOWN_S = 0.5

#: GLFW key codes the viewer passes to the key callback
KEY_BACKSPACE, KEY_P, KEY_T, KEY_N = 259, 80, 84, 78


class Playback:
    """A character, its policy's parameters, and one simulation of them."""

    def __init__(self, policy_path: Path, terrain: str = "flat", seed: int = 0) -> None:
        check_terrain(terrain)
        self.policy_path = Path(policy_path)
        self.policy = load_policy(self.policy_path)
        self.seed = seed
        self.paused = False
        self.request: tuple[str, object] | None = None
        self.load(terrain, seed)

    def load(self, terrain: str, seed: int) -> None:
        """(Re)build the scene on ``terrain`` laid out from ``seed``, at the home keyframe."""
        self.terrain, self.seed = terrain, seed
        self.character: Character = load_policy_character(
            self.policy, terrain, seed, source=self.policy_path
        )
        self.params = policy_params(self.character, self.policy, self.policy_path)
        self.model = self.character.scene.model
        self.data = mujoco.MjData(self.model)
        self.reset()

    def reset(self) -> None:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.character.scene.home_key_id)
        mujoco.mj_forward(self.model, self.data)
        self.policy_time = 0.0

    def control_step(self) -> None:
        """Targets from the policy, then one control period of physics."""
        cfg = self.character.config
        obs = self.character.task.observe(SimState.of_data(self.data))
        targets = self.character.controller.targets(
            self.params[None], obs, np.array([self.policy_time])
        )
        self.data.ctrl[:] = targets[0]
        mujoco.mj_step(self.model, self.data, nstep=cfg.n_substeps)
        self.policy_time += cfg.control_dt

    # --- offscreen ---------------------------------------------------------------------

    def record(
        self,
        out: Path,
        seconds: float,
        width: int = 640,
        height: int = 480,
        progress: Callable[[int, int], None] | None = None,
        fps: float = 30.0,
    ) -> int:
        """Render ``seconds`` of playback into an MP4 at about ``fps`` frames a second:
        a frame every ``frame_stride(fps)`` control steps (the simulation still steps
        at its control rate); returns the frames written."""
        import imageio.v2 as imageio

        out = Path(out)
        if out.suffix.lower() != ".mp4":
            raise ConfigError(f"--record {out}: videos are written as MP4; name it *.mp4")
        model = self.model
        width = min(width, model.vis.global_.offwidth)
        height = min(height, model.vis.global_.offheight)
        stride = self.frame_stride(fps)
        camera = _tracking_camera(model, self.character.scene.root_body_id)
        n_frames = self.frame_count(seconds, fps)
        with (
            mujoco.Renderer(model, height, width) as renderer,
            imageio.get_writer(
                str(out),
                fps=1.0 / self.frame_period(fps),
                codec="libx264",
                quality=7,
                macro_block_size=8,
            ) as writer,
        ):
            for frame in range(n_frames):
                for _ in range(stride):
                    self.control_step()
                renderer.update_scene(self.data, camera)
                writer.append_data(renderer.render())
                if progress:
                    progress(frame + 1, n_frames)
        return n_frames

    def frame_stride(self, fps: float) -> int:
        """Control steps between two video frames for about ``fps`` frames a second (at
        least 1: never more frames than control steps)."""
        return max(1, round(1.0 / (fps * self.character.config.control_dt)))

    def frame_period(self, fps: float) -> float:
        """The time between two of ``record``'s frames at about ``fps`` [s]: a whole
        number of control periods."""
        return self.frame_stride(fps) * self.character.config.control_dt

    def frame_count(self, seconds: float, fps: float) -> int:
        """The frames ``record`` writes for ``seconds`` [s] at about ``fps``."""
        return max(1, round(seconds / self.frame_period(fps)))

    # --- the viewer --------------------------------------------------------------------

    def handle_key(self, key: int) -> None:
        """The viewer's key callback: Backspace reset, P pause, T terrain, N seed."""
        if key == KEY_BACKSPACE:
            self.request = ("reset", None)
        elif key == KEY_P:
            self.paused = not self.paused
        elif key == KEY_T:
            names = terrain_names()
            self.request = ("terrain", names[(names.index(self.terrain) + 1) % len(names)])
        elif key == KEY_N:
            self.request = ("seed", self.seed + 1)

    def apply_request(self) -> None:
        """Carry out a pending key request (reset in place, or rebuild the scene)."""
        kind, value = self.request or (None, None)
        self.request = None
        if kind == "reset":
            self.reset()
        elif kind == "terrain":
            self.load(value, self.seed)
        elif kind == "seed":
            self.load(self.terrain, value)

    def view(
        self,
        seconds: float | None = None,
        on_frame: Callable[[Any, Playback], None] | None = None,
    ) -> None:
        """Real-time playback in the MuJoCo viewer until closed (or ``seconds`` pass).

        Args:
            on_frame: called as ``on_frame(viewer_handle, self)`` every frame, under the
                viewer's lock, before ``sync`` copies the perturbation into the data: a
                script can push the character through ``viewer_handle.perturb`` exactly as
                a Ctrl + right-drag does; setting ``self.request = ("quit", None)`` ends
                the playback.
        """
        try:
            self._view_loop(seconds, on_frame)
        finally:
            # the viewer tears its window down on its own render thread; leaving the
            # interpreter before that finishes crashes inside GLFW (seen under Xvfb)
            time.sleep(VIEWER_TEARDOWN_S)

    def _view_loop(
        self, seconds: float | None, on_frame: Callable[[Any, Playback], None] | None
    ) -> None:
        import mujoco.viewer

        dt = self.character.config.control_dt
        started = time.monotonic()
        while True:
            with mujoco.viewer.launch_passive(
                self.model, self.data, key_callback=self.handle_key
            ) as viewer:
                _follow(viewer, self.character.scene.root_body_id)
                tick = time.monotonic()
                while viewer.is_running():
                    if seconds is not None and time.monotonic() - started >= seconds:
                        return
                    if self.request is not None and self.request[0] == "quit":
                        return
                    if self.request is not None and self.request[0] != "reset":
                        break  # a new scene needs a new viewer
                    with viewer.lock():
                        if self.request is not None:
                            self.apply_request()
                        if not self.paused:
                            self.control_step()
                        if on_frame is not None:
                            on_frame(viewer, self)
                    viewer.sync()  # brings the mouse perturbation into the simulation
                    tick += dt
                    time.sleep(max(0.0, tick - time.monotonic()))
                else:
                    return
            self.apply_request()


def _tracking_camera(model: mujoco.MjModel, body_id: int) -> mujoco.MjvCamera:
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = body_id
    camera.distance = 3.0 * max(float(model.stat.extent), 0.2) * 0.5
    camera.elevation = -20.0
    camera.azimuth = 135.0
    return camera


def _follow(viewer, body_id: int) -> None:
    viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    viewer.cam.trackbodyid = body_id
    viewer.cam.distance = 1.2
    viewer.cam.elevation = -20.0
