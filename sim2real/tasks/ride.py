"""Riding tasks (paper, sections 7 and 8): the cyclist and the snowboarder.

Both glide down an incline and are scored by how far they get before falling:

    fitness = distance = length of the root's path on the floor (x, y) [m]

A fall ends the episode (the simulation stops there and the path stops growing):

- the root's up axis tilts so far that its world z drops below ``[fitness] fall_up_z``
  (the bicycle lies over; the board stands on edge or turns over), or
- ``[fitness] fall_body`` (e.g. the snowboarder's head) comes closer than
  ``fall_height`` [m] to the root along the world z axis (the rider has collapsed).

Observations are named features of the state, chosen in ``[controller] observations``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from sim2real.config import FitnessConfig
from sim2real.errors import ConfigError
from sim2real.tasks.base import (
    DIVERGED_FITNESS,
    EpisodeScore,
    ModelIndex,
    RootTrajectory,
    SimState,
    effort_cost,
    heading,
    hottest,
    no_effort,
)

Feature = Callable[[SimState], np.ndarray]


def rotation(quat: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices (columns: the body's x, y, z axes) of w x y z quaternions."""
    quat = np.asarray(quat, dtype=np.float64)
    w, x, y, z = quat[..., 0], quat[..., 1], quat[..., 2], quat[..., 3]
    out = np.empty((*quat.shape[:-1], 3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


class RideTask:
    """Distance before falling, with named observation features (see the module docstring).

    Args:
        config: the ``[fitness]`` table.
        observations: feature names, in the order the controller reads them.
        index: body ids and the root joint's addresses.
        where: the task.toml, named in errors.
    """

    #: bodies the features need; subclasses fill it
    required_bodies: tuple[str, ...] = ()
    ends_early = True

    def __init__(
        self,
        config: FitnessConfig,
        observations: tuple[str, ...],
        index: ModelIndex,
        where: str = "",
    ) -> None:
        self.config, self.index = config, index
        needed = set(self.required_bodies) | ({config.fall_body} if config.fall_body else set())
        missing = sorted(b for b in needed if b not in index.body_ids)
        if missing:
            raise ConfigError(
                f"{where}: the {config.type!r} task needs bodies named {', '.join(missing)} "
                "in the model; rename the bodies or fix [fitness] fall_body"
            )
        features = self.features()
        unknown = [name for name in observations if name not in features]
        if unknown:
            raise ConfigError(
                f"{where}: [controller] observations: unknown feature(s) {', '.join(unknown)} "
                f"for the {config.type!r} task; valid: {', '.join(features)}"
            )
        self.observation_names = tuple(observations)
        self._observe = [features[name] for name in observations]
        self._axes_cache: tuple[SimState | None, np.ndarray] = (None, np.zeros((0, 3, 3)))

    # --- state helpers -----------------------------------------------------------------

    def _root_quat(self, state: SimState) -> np.ndarray:
        adr = self.index.root_qpos_adr
        return state.qpos[:, adr + 3 : adr + 7]

    def _root_axes(self, state: SimState) -> np.ndarray:
        """The root's rotation matrices, computed once per state (fallen, then observe).

        The cache is one tuple, replaced whole, so that a viewer thread sharing the task
        never reads another thread's matrices.
        """
        cache = self._axes_cache
        if cache[0] is not state:
            cache = (state, rotation(self._root_quat(state)))
            self._axes_cache = cache
        return cache[1]

    def _roll(self, state: SimState) -> np.ndarray:
        """Lean [rad] of the root about its forward axis: asin of its y axis' world z."""
        return np.arcsin(np.clip(self._root_axes(state)[:, 2, 1], -1.0, 1.0))

    def _roll_rate(self, state: SimState) -> np.ndarray:
        """Angular velocity [rad/s] about the root's own forward (x) axis."""
        return state.qvel[:, self.index.root_qvel_adr + 3]

    def _pitch(self, state: SimState) -> np.ndarray:
        """Tilt [rad] of the root's forward (x) axis above the horizontal: nose up > 0."""
        return np.arcsin(np.clip(self._root_axes(state)[:, 2, 0], -1.0, 1.0))

    def _pitch_rate(self, state: SimState) -> np.ndarray:
        """Angular velocity [rad/s] about the root's own lateral (y) axis: nose down > 0."""
        return state.qvel[:, self.index.root_qvel_adr + 4]

    def _heading(self, state: SimState) -> np.ndarray:
        """Yaw [rad] of the root's forward axis from the world +x axis (the fall line of
        the riders' slopes, whose gravity is tilted along +x), in (-pi, pi]."""
        axes = self._root_axes(state)
        return np.arctan2(axes[:, 1, 0], axes[:, 0, 0])

    def _yaw_rate(self, state: SimState) -> np.ndarray:
        """Angular velocity [rad/s] about the root's own up (z) axis."""
        return state.qvel[:, self.index.root_qvel_adr + 5]

    def _speed(self, state: SimState) -> np.ndarray:
        """Root speed on the floor plane [m/s]."""
        adr = self.index.root_qvel_adr
        return np.hypot(state.qvel[:, adr], state.qvel[:, adr + 1])

    def _root_velocity_along(self, axis: int, state: SimState) -> np.ndarray:
        """The root's linear velocity [m/s] along its own ``axis`` (0 x, 1 y, 2 z): a free
        joint's linear velocity is in world coordinates, the axes are the root's."""
        adr = self.index.root_qvel_adr
        velocity = state.qvel[:, adr : adr + 3]
        return np.einsum("bi,bi->b", velocity, self._root_axes(state)[:, :, axis])

    def _slip(self, state: SimState) -> np.ndarray:
        """Sideslip [m/s]: the root's velocity along its own lateral (y) axis, > 0 toward
        +y. A board that meets the snow slipping sideways catches its edge."""
        return self._root_velocity_along(1, state)

    def _sink(self, state: SimState) -> np.ndarray:
        """The root's velocity [m/s] along its own up (z) axis, > 0 rising off the snow."""
        return self._root_velocity_along(2, state)

    def _turn_accel(self, state: SimState) -> np.ndarray:
        """Centripetal acceleration [m/s^2] of the root's turn: speed times yaw rate, > 0
        turning left (the yaw rate is about the root's own up axis, so this is close while
        the root is near level). A rider balances a turn by leaning into it by
        atan(this / g), so a network that sees it can scale its lean with speed."""
        return self._speed(state) * self._yaw_rate(state)

    def _across(self, body: str) -> Feature:
        """Offset [m] of ``body`` from the root along the root's y axis (across it)."""
        body_id = self.index.body_ids[body]
        adr = self.index.root_qpos_adr

        def feature(state: SimState) -> np.ndarray:
            offset = state.xpos[:, body_id] - state.qpos[:, adr : adr + 3]
            return np.einsum("bi,bi->b", offset, self._root_axes(state)[:, :, 1])

        return feature

    def _joint_angle(self, qpos_adr: int) -> Feature:
        """A hinge joint's angle [rad] (a slide joint's position [m])."""
        return lambda state: state.qpos[:, qpos_adr]

    def _joint_rate(self, qvel_adr: int) -> Feature:
        """A hinge joint's angular velocity [rad/s] (a slide joint's velocity [m/s])."""
        return lambda state: state.qvel[:, qvel_adr]

    def joint_features(self) -> dict[str, Feature]:
        """``<joint>`` (its angle [rad]) and ``<joint>_rate`` [rad/s] of every named hinge or
        slide joint: the rider's posture, e.g. how far a knee gives under a bump."""
        out: dict[str, Feature] = {}
        for name, (qpos_adr, qvel_adr) in self.index.joint_adr.items():
            out[name] = self._joint_angle(qpos_adr)
            out[f"{name}_rate"] = self._joint_rate(qvel_adr)
        return out

    def _sensor(self, sensor_adr: int) -> Feature:
        """A one-value sensor's reading (its own units, e.g. a rangefinder's distance [m])."""

        def feature(state: SimState) -> np.ndarray:
            if state.sensordata is None:
                raise ValueError("this simulation state carries no sensor readings")
            return state.sensordata[:, sensor_adr]

        return feature

    def sensor_features(self) -> dict[str, Feature]:
        """``<sensor>``: the reading of every named one-value sensor of the model, e.g. a
        rangefinder that looks at the snow ahead of the board's nose."""
        return {name: self._sensor(adr) for name, adr in self.index.sensor_adr.items()}

    def features(self) -> dict[str, Feature]:
        """The observation features this task offers, by name."""
        return {"speed": self._speed}

    # --- Task protocol -----------------------------------------------------------------

    def observe(self, state: SimState) -> np.ndarray:
        out = np.empty((state.qpos.shape[0], len(self._observe)))
        for i, feature in enumerate(self._observe):
            out[:, i] = feature(state)
        return out

    def fallen(self, state: SimState) -> np.ndarray:
        fell = self._root_axes(state)[:, 2, 2] < self.config.fall_up_z
        if self.config.fall_body:
            body = state.xpos[:, self.index.body_ids[self.config.fall_body], 2]
            root = state.qpos[:, self.index.root_qpos_adr + 2]
            fell |= body - root < self.config.fall_height
        return fell

    def score(
        self,
        trajectory: RootTrajectory,
        diverged: np.ndarray,
        fallen: np.ndarray,
        effort: np.ndarray | None = None,
    ) -> EpisodeScore:
        """Distance along the path; ``[fitness] effort_penalty`` costs effort as for the
        spider, and ``fall_penalty`` [m] is taken from an episode that ends in a fall."""
        xy = trajectory.pos[..., :2]
        distance = np.sum(np.linalg.norm(np.diff(xy, axis=1), axis=-1), axis=1)
        start_heading = heading(trajectory.quat[:, 0])
        displacement = xy[:, -1] - xy[:, 0]
        lateral = np.abs(
            displacement[:, 0] * start_heading[:, 1] - displacement[:, 1] * start_heading[:, 0]
        )
        diverged = np.asarray(diverged, dtype=bool)
        servo_effort = no_effort(len(distance), effort)
        effort = hottest(servo_effort)
        fell = np.asarray(fallen, dtype=bool) | diverged
        fitness = (
            distance - effort_cost(self.config, servo_effort) - self.config.fall_penalty * fell
        )
        return EpisodeScore(
            fitness=np.where(diverged, DIVERGED_FITNESS, fitness),
            distance=np.where(diverged, 0.0, distance),
            lateral=np.where(diverged, 0.0, lateral),
            fell=fell,
            diverged=diverged,
            effort=np.where(diverged, 0.0, effort),
        )


class CyclistTask(RideTask):
    """The cyclist (section 8): ``lean`` [rad], ``lean_rate`` [rad/s], ``speed`` [m/s]."""

    def features(self) -> dict[str, Feature]:
        return {"lean": self._roll, "lean_rate": self._roll_rate, "speed": self._speed}


class SnowboarderTask(RideTask):
    """The snowboarder (section 7).

    Features: ``head_across`` and ``hip_across`` (the head's and the pelvis' offsets
    across the board, relative to it [m], as in the paper), ``edge`` (the board's roll
    [rad]), ``edge_rate`` [rad/s] and ``speed`` [m/s]; ``pitch`` (the board's nose above
    the horizontal [rad]), ``pitch_rate`` [rad/s], ``heading`` (the board's yaw from the
    fall line, world +x [rad]) and ``yaw_rate`` [rad/s]; ``turn_accel`` (speed times yaw
    rate [m/s^2], what a turn asks the rider to lean against); ``slip`` and ``sink`` (the
    board's velocity along its own lateral and up axes [m/s]); each joint's angle and rate
    (``L_ankle``, ``L_ankle_rate``, ..., ``RideTask.joint_features``); and each named
    one-value sensor's reading (``RideTask.sensor_features``).
    """

    required_bodies = ("head", "pelvis")

    def features(self) -> dict[str, Feature]:
        return {
            "head_across": self._across("head"),
            "hip_across": self._across("pelvis"),
            "edge": self._roll,
            "edge_rate": self._roll_rate,
            "speed": self._speed,
            "pitch": self._pitch,
            "pitch_rate": self._pitch_rate,
            "heading": self._heading,
            "yaw_rate": self._yaw_rate,
            "turn_accel": self._turn_accel,
            "slip": self._slip,
            "sink": self._sink,
            **self.joint_features(),
            **self.sensor_features(),
        }
