"""The simulations of a PPO run and the transitions they give.

``layouts`` simulations are stepped together (envs/episodes.py's BatchEpisodes, one
``mujoco.batch``), simulation k on the layout of terrain seed k, each episode from a
start drawn as ``evaluate`` draws its trials (heading, speed, joint noise; ``start_speed``
replaces the task's speeds). Actions are
sampled around the actor's pre-tanh outputs; the simulation gets their tanh (with
``loop_dofs``, of the servos' outputs they make: rl/loop_dofs.py). Reward per
control step: the path the root travelled [m] plus ``alive`` [m/s] times the control
period (times ``reward_scale``, which keeps the critic's values near 1), so a fall costs
what the ride would still have earned; with ``speed_cap``, the path beyond that speed
counts against the reward instead (``path_reward``); with ``penalize``, less each named
feature's square times its weight (``posture_penalty``); an episode that reaches its length
is truncated, its last state's value bootstrapped.
"""

from __future__ import annotations

import numpy as np

from sim2real.envs.episodes import BatchEpisodes
from sim2real.envs.setup import draw_start
from sim2real.errors import ConfigError
from sim2real.optim.ppo import Batch, gae, gaussian_logp
from sim2real.rl.learner import Learner, critic_names, critic_scale
from sim2real.sim.observations import NamedObservations
from sim2real.sim.scene import load_scene

RECENT = 200  # episodes the progress figures average over


def path_reward(step: np.ndarray, dt: float, speed_cap: float | None) -> np.ndarray:
    """The path term of a control step's reward [m]: the path ``step`` [m] travelled in
    ``dt`` [s]; with ``speed_cap`` [m/s], the path up to ``speed_cap * dt`` minus what
    it went beyond that, so the term is largest at that speed and falls off above it."""
    if speed_cap is None:
        return step
    limit = speed_cap * dt
    return np.minimum(step, limit) - np.maximum(step - limit, 0.0)


def posture_penalty(features: np.ndarray, weights: np.ndarray, dt: float) -> np.ndarray:
    """What ``penalize`` takes from a control step's reward [m]: the sum over features of
    weight [m/s per unit squared] times the feature's square, times ``dt`` [s]; (N, F)
    ``features``, a simulation that diverged (not finite) costs nothing here."""
    features = np.where(np.isfinite(features), features, 0.0)
    return (features**2 @ weights) * dt


class Rollouts:
    """The run's simulations, the episodes in flight and the last RECENT that ended."""

    def __init__(self, learner: Learner, rng: np.random.Generator) -> None:
        s = learner.settings
        if s.start_speed is not None and not 0.0 <= s.start_speed[0] <= s.start_speed[1]:
            raise ConfigError(
                f"start speeds {s.start_speed} [m/s]: give (low, high) with 0 <= low <= high"
            )
        self.settings, self.learner, self.rng = s, learner, rng
        character = learner.character
        self.character = character
        self.episodes = BatchEpisodes(
            character,
            s.layouts,
            s.threads,
            learner.observation_names,
            s.seconds,
            running_score=False,  # the rewards are made here
        )
        if s.layouts > 1 and s.terrain != "flat":
            others = [load_scene(character.config, s.terrain, k).model for k in range(1, s.layouts)]
            self.episodes.batch.set_models([character.scene.model, *others])  # layout 0 loaded
        names = tuple(name for name, _ in s.penalize)
        self.penalized = NamedObservations(character, names) if names else None
        self.penalty_weights = np.array([weight for _, weight in s.penalize])
        extra = critic_names(character, s.critic_joints)
        self.critic_observations = NamedObservations(character, extra) if extra else None
        self.critic_scale = critic_scale(character, s.critic_joints)
        self.finished: list[tuple[bool, float, float]] = []  # (fell, time up [s], path [m])
        self.episode_count = 0
        self.path = np.zeros(s.layouts)
        self.obs = np.zeros((s.layouts, len(learner.observation_names)))

    def critic_features(self, x: np.ndarray) -> np.ndarray:
        """The critic's inputs: the actor's ``x``, then (``critic_joints``) every joint's
        angle over its half range and rate over 5 rad/s, from the simulations' state now."""
        if self.critic_observations is None:
            return x
        extra = self.critic_observations.observe(self.episodes.state()) / self.critic_scale
        return np.hstack([x, extra])

    def start_all(self) -> None:
        """A new episode in every simulation (each checkpoint does it: rl/run.py)."""
        self.obs = self._reset(np.arange(self.settings.layouts))
        self.path[:] = 0.0

    def _reset(self, ids: np.ndarray) -> np.ndarray:
        noise, start = draw_start(self.character, self.rng, len(ids), self.settings.start_speed)
        return self.episodes.reset(ids, noise, start)

    def _value(self, x: np.ndarray) -> np.ndarray:
        return self.learner.critic.forward(self.critic_features(x))[0][:, 0]

    def collect(self) -> tuple[Batch, dict[str, float]]:
        """``steps`` control steps of every simulation, sampled from the actor: the
        iteration's batch (advantages by GAE) and the progress figures."""
        s, ep, learner = self.settings, self.episodes, self.learner
        n, rows = s.layouts, np.arange(s.layouts)
        dt = self.character.config.control_dt
        log_std = learner.log_std
        shape = (s.steps, n)
        xs = np.zeros((*shape, self.obs.shape[1]))
        cxs = np.zeros((*shape, self.obs.shape[1] + len(self.critic_scale)))
        us = np.zeros((*shape, len(log_std)))
        logps, rewards, ended = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        values = np.zeros((s.steps + 1, n))
        for t in range(s.steps):
            x = learner.features(self.obs)
            mean, _ = learner.actor.forward(x)
            u = mean + np.exp(log_std) * self.rng.standard_normal(mean.shape)
            cx = self.critic_features(x)
            xs[t], us[t], logps[t], cxs[t] = x, u, gaussian_logp(mean, log_std, u), cx
            values[t] = learner.critic.forward(cx)[0][:, 0]
            result = ep.step(np.tanh(learner.servo_outputs(u)))
            k = ep.k
            step = np.linalg.norm(
                ep.trajectory[rows, k, :2] - ep.trajectory[rows, k - 1, :2], axis=1
            )
            step = np.where(result.diverged, 0.0, step)
            self.path += step
            reward = path_reward(step, dt, s.speed_cap) + s.alive * dt
            if self.penalized is not None:  # the state after the step, before any reset
                posture = self.penalized.observe(ep.state())
                reward = reward - posture_penalty(posture, self.penalty_weights, dt)
            reward = reward * s.reward_scale
            truncated, terminated = result.truncated, result.terminated
            if truncated.any():  # the state after the step, before any reset
                last = self._value(learner.features(result.observation))
                reward = reward + np.where(truncated, s.gamma * last, 0.0)
            rewards[t], ended[t] = reward, terminated | truncated
            self.obs = self._end_episodes(result.observation, terminated, truncated, k * dt)
        values[s.steps] = self._value(learner.features(self.obs))
        advantage = gae(rewards, values, ended, s.gamma, s.lam)
        returns = advantage + values[:-1]

        def flat(a: np.ndarray) -> np.ndarray:
            return a.reshape(s.steps * n, *a.shape[2:])

        batch = Batch(flat(xs), flat(us), flat(logps), flat(advantage), flat(returns), flat(cxs))
        return batch, self.progress()

    def _end_episodes(
        self, obs: np.ndarray, terminated: np.ndarray, truncated: np.ndarray, up: np.ndarray
    ) -> np.ndarray:
        """Count the episodes that ended (``up`` [s] each) and start new ones there; the
        observations with theirs in place."""
        done = np.flatnonzero(terminated | truncated)
        for i in done:
            self.finished.append((bool(terminated[i]), float(up[i]), float(self.path[i])))
        if len(done):
            self.episode_count += len(done)
            self.finished = self.finished[-RECENT:]
            self.path[done] = 0.0
            obs = obs.copy()
            obs[done] = self._reset(done)
        return obs

    def progress(self) -> dict[str, float]:
        """Fall fraction, time up [s] and path [m] of the last RECENT episodes."""
        if not self.finished:
            return {"fell": float("nan"), "time_up_s": float("nan"), "path_m": float("nan")}
        fell, up, path = (np.asarray(c, float) for c in zip(*self.finished, strict=True))
        return {"fell": fell.mean(), "time_up_s": up.mean(), "path_m": path.mean()}
