"""Proximal policy optimization (Schulman et al. 2017) for the riders' tanh networks, in numpy.

The actor is the MLP controller's own network (controllers/mlp.py): tanh hidden layers,
and an output layer whose pre-tanh value ``u`` is the mean of a Gaussian with one learnt
standard deviation per joint; the simulation receives ``tanh(u)`` as its normalized
action, so the deterministic policy (the mean) is exactly the MLP controller's
``center + half_range * tanh(...)`` and its weights drop into a policy.json unchanged.
The critic is a separate tanh network with a linear output (the value of a state).

Everything here is plain arrays: ``Mlp`` (forward and backward), ``Adam``, ``gae`` and
``ppo_update``; the run that collects episodes is rl/ (``sim2real ppo``).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

LOG_2PI = float(np.log(2.0 * np.pi))


class Mlp:
    """tanh hidden layers, a linear output: ``layers`` is [(W (out, in), b (out,)), ...]."""

    def __init__(self, layers: list[tuple[np.ndarray, np.ndarray]]) -> None:
        self.layers = [
            (np.array(w, dtype=np.float64), np.array(b, dtype=np.float64)) for w, b in layers
        ]

    @classmethod
    def random(cls, sizes: list[int], rng: np.random.Generator, out_scale: float = 1.0) -> Mlp:
        """Layers of ``sizes`` (inputs first), weights ~ N(0, 1/fan_in), biases 0; the
        output layer's weights times ``out_scale``."""
        layers = []
        for k, (n_in, n_out) in enumerate(itertools.pairwise(sizes)):
            w = rng.normal(0.0, 1.0 / np.sqrt(n_in), (n_out, n_in))
            layers.append((w * (out_scale if k == len(sizes) - 2 else 1.0), np.zeros(n_out)))
        return cls(layers)

    def forward(self, x: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """(B, out) output for (B, in) inputs, and the layers' inputs (for ``backward``)."""
        inputs = [x]
        h = x
        for k, (w, b) in enumerate(self.layers):
            z = h @ w.T + b
            h = z if k == len(self.layers) - 1 else np.tanh(z)
            inputs.append(h)
        return h, inputs

    def backward(self, inputs: list[np.ndarray], grad_out: np.ndarray) -> list[np.ndarray]:
        """Gradients [dW0, db0, dW1, db1, ...] of a loss whose gradient with respect to
        the output is ``grad_out`` (B, out)."""
        grads: list[np.ndarray] = []
        g = grad_out
        for k in reversed(range(len(self.layers))):
            w, _ = self.layers[k]
            h_in = inputs[k]
            grads = [g.T @ h_in, g.sum(axis=0), *grads]
            if k > 0:
                g = (g @ w) * (1.0 - h_in * h_in)  # h_in = tanh(z) of the layer below
        return grads

    def params(self) -> list[np.ndarray]:
        """The weight and bias arrays (views: an optimizer updates them in place)."""
        return [a for layer in self.layers for a in layer]


class Adam:
    """Adam (Kingma and Ba) over a list of arrays, updated in place."""

    def __init__(self, params: list[np.ndarray], lr: float) -> None:
        self.lr, self.t = lr, 0
        self.m = [np.zeros_like(p) for p in params]
        self.v = [np.zeros_like(p) for p in params]

    def step(self, params: list[np.ndarray], grads: list[np.ndarray]) -> None:
        self.t += 1
        c1, c2 = 1.0 - 0.9**self.t, 1.0 - 0.999**self.t
        for p, g, m, v in zip(params, grads, self.m, self.v, strict=True):
            m *= 0.9
            m += 0.1 * g
            v *= 0.999
            v += 0.001 * g * g
            p -= self.lr * (m / c1) / (np.sqrt(v / c2) + 1e-8)

    def state(self) -> dict[str, np.ndarray]:
        out = {"t": np.array(self.t)}
        for i, (m, v) in enumerate(zip(self.m, self.v, strict=True)):
            out[f"m{i}"], out[f"v{i}"] = m, v
        return out

    def load(self, state: dict[str, np.ndarray]) -> None:
        self.t = int(state["t"])
        for i in range(len(self.m)):
            self.m[i][...] = state[f"m{i}"]
            self.v[i][...] = state[f"v{i}"]


def gaussian_logp(mean: np.ndarray, log_std: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(B,) log-density of samples ``u`` (B, J) of independent Gaussians."""
    z = (u - mean) * np.exp(-log_std)
    return np.sum(-0.5 * z * z - log_std - 0.5 * LOG_2PI, axis=1)


def gae(
    rewards: np.ndarray, values: np.ndarray, ended: np.ndarray, gamma: float, lam: float
) -> np.ndarray:
    """Generalized advantage estimates (T, N) of T steps of N simulations.

    Args:
        rewards: (T, N); a step that truncated its episode already holds the discounted
            value of its last state (the run adds it), one that ended it by a fall nothing.
        values: (T + 1, N) the critic's values; row T is the state after the last step.
        ended: (T, N) the episode ended at this step (fell or truncated): nothing after
            it is credited to it.
    """
    steps = rewards.shape[0]
    out = np.zeros_like(rewards)
    last = np.zeros(rewards.shape[1])
    for t in reversed(range(steps)):
        going = 1.0 - ended[t]
        delta = rewards[t] + gamma * values[t + 1] * going - values[t]
        last = delta + gamma * lam * going * last
        out[t] = last
    return out


@dataclass(frozen=True)
class PpoConfig:
    """The update's settings: clip ratio, epochs over the batch, minibatch size, the
    learning rates of actor and critic, and the bound on the actor's weights (the MLP's
    ``weight_limit``: the weights stay in the box the annealer searches)."""

    clip: float = 0.2
    epochs: int = 8
    minibatch: int = 1024
    lr_actor: float = 5e-4
    lr_critic: float = 1e-3
    weight_limit: float = 1.0


@dataclass
class Batch:
    """One iteration's transitions, flattened: the actor's inputs (B, n_obs) scaled as the
    MLP scales them, pre-tanh actions ``u`` (B, J), their log-densities, advantages and
    returns (B,), and the critic's inputs (B, n_critic; None: the actor's). The critic may
    read more than the policy (every joint's angle and rate): it only trains."""

    x: np.ndarray
    u: np.ndarray
    logp: np.ndarray
    advantage: np.ndarray
    returns: np.ndarray
    critic_x: np.ndarray | None = None

    def rows(self, rows: np.ndarray, advantage: np.ndarray) -> Batch:
        """The minibatch of ``rows``, with ``advantage`` (normalized) in place of its own."""
        cx = None if self.critic_x is None else self.critic_x[rows]
        return Batch(
            self.x[rows], self.u[rows], self.logp[rows], advantage[rows], self.returns[rows], cx
        )


def actor_loss_grads(
    actor: Mlp, log_std: np.ndarray, batch: Batch, clip: float
) -> tuple[float, list[np.ndarray], np.ndarray, dict[str, float]]:
    """The clipped surrogate loss (to minimize) of ``batch`` (advantages as given), its
    gradients for the actor's arrays and for ``log_std``, and the step's KL estimate and
    clipped fraction."""
    mean, inputs = actor.forward(batch.x)
    logp = gaussian_logp(mean, log_std, batch.u)
    ratio = np.exp(logp - batch.logp)
    adv = batch.advantage
    n = len(adv)
    loss = -float(np.mean(np.minimum(ratio * adv, np.clip(ratio, 1 - clip, 1 + clip) * adv)))
    active = ((adv > 0) & (ratio < 1 + clip)) | ((adv < 0) & (ratio > 1 - clip))
    dlogp = -np.where(active, adv * ratio, 0.0) / n  # inf * 0 would be NaN
    var = np.exp(2.0 * log_std)
    diff = batch.u - mean
    grads = actor.backward(inputs, dlogp[:, None] * diff / var)
    g_log_std = np.sum(dlogp[:, None] * (diff * diff / var - 1.0), axis=0)
    stats = {"kl": float(np.mean(batch.logp - logp)), "clipped": float(np.mean(~active))}
    return loss, grads, g_log_std, stats


def critic_loss_grads(critic: Mlp, batch: Batch) -> tuple[float, list[np.ndarray]]:
    """Mean squared error of the critic's values against ``batch.returns``; its gradients."""
    value, inputs = critic.forward(batch.x if batch.critic_x is None else batch.critic_x)
    err = value[:, 0] - batch.returns
    return float(np.mean(err * err)), critic.backward(inputs, (2.0 * err / len(err))[:, None])


def ppo_update(
    actor: Mlp,
    log_std: np.ndarray,
    critic: Mlp,
    opt_actor: Adam,
    opt_critic: Adam,
    batch: Batch,
    cfg: PpoConfig,
    rng: np.random.Generator,
    train_actor: bool = True,
) -> dict[str, float]:
    """``cfg.epochs`` passes over ``batch`` in shuffled minibatches: the critic always, the
    actor (and ``log_std``, in place) unless ``train_actor`` is False (the critic's warm-up
    on a policy it has not seen). Advantages are normalized over the batch. Returns the
    mean KL estimate, clipped fraction and critic loss."""
    adv = (batch.advantage - batch.advantage.mean()) / (batch.advantage.std() + 1e-8)
    size = len(adv)
    totals = {"kl": 0.0, "clipped": 0.0, "value_loss": 0.0}
    count = 0
    for _ in range(cfg.epochs):
        order = rng.permutation(size)
        for start in range(0, size, cfg.minibatch):
            rows = order[start : start + cfg.minibatch]
            mini = batch.rows(rows, adv)
            value_loss, g_critic = critic_loss_grads(critic, mini)
            opt_critic.step(critic.params(), g_critic)
            totals["value_loss"] += value_loss
            count += 1
            if not train_actor:
                continue
            _, g_actor, g_log_std, stats = actor_loss_grads(actor, log_std, mini, cfg.clip)
            arrays = [*actor.params(), log_std]
            opt_actor.step(arrays, [*g_actor, g_log_std])
            for a in actor.params():
                np.clip(a, -cfg.weight_limit, cfg.weight_limit, out=a)
            totals["kl"] += stats["kl"]
            totals["clipped"] += stats["clipped"]
    return {k: v / max(count, 1) for k, v in totals.items()}
