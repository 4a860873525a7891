"""Visual annealing in the MuJoCo viewer: the candidates, animated while the run goes on.

``CandidateViewer`` owns a viewer window on its own thread. The annealing loop
hands it parameter vectors with ``show(params)`` (every ``--visual-every``-th
candidate); the viewer plays the latest one from the home keyframe in real time (a
whole episode, then the next latest), so a run that is not converging can be
spotted and stopped early (paper, section 4). Frames are paced to FRAME_RATE_HZ so
the window costs the annealing little. Closing the window stops the animation,
never the run.
"""

from __future__ import annotations

import threading
import time

import mujoco
import numpy as np

from sim2real.sim.character import Character
from sim2real.tasks.base import SimState

#: how long the viewer's render thread needs to close its window [s]
VIEWER_TEARDOWN_S = 0.5
#: frames per second drawn while a candidate plays (it plays in real time regardless)
FRAME_RATE_HZ = 6.0
#: seconds between frames while no candidate is waiting
IDLE_FRAME_S = 0.5
#: render flags turned off: with software GL (Xvfb) a frame costs ~30 ms of CPU
CHEAP_FRAME_OFF = (
    mujoco.mjtRndFlag.mjRND_SHADOW,
    mujoco.mjtRndFlag.mjRND_REFLECTION,
    mujoco.mjtRndFlag.mjRND_SKYBOX,
)
#: how long the lock is left free for the render thread to take one frame [s]
DRAW_WINDOW_S = 0.003


class CandidateViewer:
    """Animates candidates of ``character`` for ``episode_seconds`` each."""

    def __init__(self, character: Character, episode_seconds: float) -> None:
        self.character = character
        self.episode_seconds = episode_seconds
        self.model = character.scene.model
        self.data = mujoco.MjData(self.model)
        self._latest: np.ndarray | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.shown = 0
        self._thread = threading.Thread(target=self._run, name="visual-anneal", daemon=True)

    def start(self) -> CandidateViewer:
        self._thread.start()
        return self

    def show(self, params: np.ndarray) -> None:
        """Hand over the newest candidate (cheap; the viewer picks it up when it is free)."""
        with self._lock:
            self._latest = np.array(params, dtype=np.float64)

    @property
    def window_open(self) -> bool:
        return self._thread.is_alive()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        time.sleep(VIEWER_TEARDOWN_S)  # see sim2real.viz.playback.VIEWER_TEARDOWN_S

    def _take(self) -> np.ndarray | None:
        with self._lock:
            params, self._latest = self._latest, None
        return params

    def _hold(self, viewer, seconds: float) -> None:
        """Keep the viewer's render thread from drawing for ``seconds`` [s].

        The passive viewer's render thread takes the viewer lock once per frame and,
        without a vertical sync (Xvfb, software GL), draws as fast as it can, taking a
        whole core from the annealing. Holding the lock paces it instead.
        """
        with viewer.lock():
            self._stop.wait(seconds)

    def _let_draw(self) -> None:
        """Leave the lock free for a moment: the render thread draws one frame."""
        time.sleep(DRAW_WINDOW_S)

    def _play(self, viewer, params: np.ndarray, frame_period: float) -> None:
        """One episode of ``params`` in real time, one frame every ``frame_period`` [s].

        The lock is held from frame to frame (physics and waiting alike), so the render
        thread draws exactly once per frame period, right after ``sync``.
        """
        cfg = self.character.config
        n_steps = round(self.episode_seconds / cfg.control_dt)
        steps_per_frame = max(1, round(frame_period / cfg.control_dt))
        with viewer.lock():
            mujoco.mj_resetDataKeyframe(self.model, self.data, self.character.scene.home_key_id)
        tick = time.monotonic()
        for first in range(0, n_steps, steps_per_frame):
            if not viewer.is_running() or self._stop.is_set():
                return
            with viewer.lock():
                for k in range(first, min(first + steps_per_frame, n_steps)):
                    obs = self.character.task.observe(SimState.of_data(self.data))
                    targets = self.character.controller.targets(
                        params[None], obs, np.array([k * cfg.control_dt])
                    )
                    self.data.ctrl[:] = targets[0]
                    mujoco.mj_step(self.model, self.data, nstep=cfg.n_substeps)
                    tick += cfg.control_dt
                    self._stop.wait(max(0.0, tick - time.monotonic()))
            viewer.sync()
            self._let_draw()

    def _run(self) -> None:
        import mujoco.viewer

        scene = self.character.scene
        frame_period = 1.0 / FRAME_RATE_HZ
        with mujoco.viewer.launch_passive(
            self.model, self.data, show_left_ui=False, show_right_ui=False
        ) as viewer:
            viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            viewer.cam.trackbodyid = scene.root_body_id
            viewer.cam.distance = 1.2
            with viewer.lock():
                for flag in CHEAP_FRAME_OFF:
                    viewer.user_scn.flags[flag] = 0  # cheaper frames, same picture of the gait
            while viewer.is_running() and not self._stop.is_set():
                params = self._take()
                if params is None:
                    viewer.sync()
                    self._let_draw()
                    self._hold(viewer, IDLE_FRAME_S)
                    continue
                self.shown += 1
                self._play(viewer, params, frame_period)
