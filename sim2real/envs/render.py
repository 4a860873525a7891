"""``render_mode="rgb_array"``: offscreen frames with ``mujoco.Renderer``.

The project's offscreen renderer (``viz/playback.py``'s ``record``) is a
``mujoco.Renderer`` with a camera that tracks the root body; viz/ is floor 9 and the
environments floor 8, so they use ``mujoco.Renderer`` directly the same way (a dozen
lines) rather than import up. Needs an OpenGL backend: ``MUJOCO_GL=egl`` (or
``osmesa``) on a machine without a display.
"""

from __future__ import annotations

import mujoco
import numpy as np

#: frame size [px] (clamped to the model's offscreen buffer)
WIDTH, HEIGHT = 480, 360


class FrameRenderer:
    """RGB frames (H, W, 3) uint8 of one simulation, the camera tracking ``root_body``."""

    def __init__(self, model: mujoco.MjModel, root_body: int) -> None:
        width = min(WIDTH, model.vis.global_.offwidth)
        height = min(HEIGHT, model.vis.global_.offheight)
        self._renderer = mujoco.Renderer(model, height, width)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = root_body
        self.camera.distance = 1.5 * max(float(model.stat.extent), 0.2)  # as viz/playback.py
        self.camera.elevation, self.camera.azimuth = -20.0, 135.0

    def render(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """The frame of ``data`` (its kinematics computed)."""
        del model  # the renderer keeps its own; per-simulation fields do not change looks
        self._renderer.update_scene(data, self.camera)
        return self._renderer.render().copy()

    def close(self) -> None:
        self._renderer.close()
