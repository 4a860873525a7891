"""PPO's pieces (optim/ppo.py): gradients against finite differences, GAE against its
definition, and an update that moves a policy toward the better action."""

from __future__ import annotations

import numpy as np
import pytest

from sim2real.optim.ppo import (
    Adam,
    Batch,
    Mlp,
    PpoConfig,
    actor_loss_grads,
    critic_loss_grads,
    gae,
    gaussian_logp,
    ppo_update,
)


def numeric_grad(f, array: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    grad = np.zeros_like(array)
    for idx in np.ndindex(array.shape):
        keep = array[idx]
        array[idx] = keep + eps
        up = f()
        array[idx] = keep - eps
        down = f()
        array[idx] = keep
        grad[idx] = (up - down) / (2 * eps)
    return grad


def test_mlp_backward_matches_finite_differences() -> None:
    rng = np.random.default_rng(0)
    net = Mlp.random([3, 5, 4, 2], rng)
    x = rng.normal(size=(7, 3))
    target = rng.normal(size=(7, 2))

    def loss() -> float:
        return float(np.sum((net.forward(x)[0] - target) ** 2))

    out, inputs = net.forward(x)
    grads = net.backward(inputs, 2 * (out - target))
    for array, grad in zip(net.params(), grads, strict=True):
        np.testing.assert_allclose(grad, numeric_grad(loss, array), rtol=1e-5, atol=1e-7)


def test_gaussian_logp_is_the_normal_density() -> None:
    mean, log_std, u = np.array([[0.5, -1.0]]), np.log(np.array([0.3, 2.0])), np.array([[0.2, 1.0]])
    sd = np.exp(log_std)
    expected = np.sum(-0.5 * ((u - mean) / sd) ** 2 - np.log(sd * np.sqrt(2 * np.pi)))
    assert gaussian_logp(mean, log_std, u)[0] == pytest.approx(expected)


def _batch(rng: np.random.Generator, actor: Mlp, log_std: np.ndarray, n: int = 64) -> Batch:
    x = rng.normal(size=(n, 3))
    mean = actor.forward(x)[0]
    u = mean + np.exp(log_std) * rng.normal(size=mean.shape)
    # the data's policy differs a little from the actor, so that some ratios are clipped
    logp_old = gaussian_logp(mean, log_std, u) + rng.normal(0, 0.3, n)
    return Batch(x, u, logp_old, rng.normal(size=n), rng.normal(size=n))


def test_actor_gradients_match_finite_differences() -> None:
    rng = np.random.default_rng(1)
    actor = Mlp.random([3, 4, 2], rng)
    log_std = np.log(np.array([0.3, 0.5]))
    batch = _batch(rng, actor, log_std)

    def loss() -> float:
        return actor_loss_grads(actor, log_std, batch, 0.2)[0]

    _, grads, g_log_std, stats = actor_loss_grads(actor, log_std, batch, 0.2)
    assert 0.0 < stats["clipped"] < 1.0  # both branches of the clipped objective are checked
    for array, grad in zip(actor.params(), grads, strict=True):
        np.testing.assert_allclose(grad, numeric_grad(loss, array), rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(g_log_std, numeric_grad(loss, log_std), rtol=1e-4, atol=1e-7)


def test_critic_gradients_match_finite_differences() -> None:
    rng = np.random.default_rng(2)
    critic = Mlp.random([3, 6, 1], rng)
    batch = _batch(rng, Mlp.random([3, 2, 2], rng), np.zeros(2))
    _, grads = critic_loss_grads(critic, batch)
    for array, grad in zip(critic.params(), grads, strict=True):
        numeric = numeric_grad(lambda: critic_loss_grads(critic, batch)[0], array)
        np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-8)


def test_gae_is_the_discounted_sum_of_td_errors_within_each_episode() -> None:
    rng = np.random.default_rng(3)
    steps, gamma, lam = 6, 0.9, 0.8
    rewards = rng.normal(size=(steps, 2))
    values = rng.normal(size=(steps + 1, 2))
    ended = np.zeros((steps, 2))
    ended[2, 1] = 1.0  # simulation 1's episode ends at step 2
    out = gae(rewards, values, ended, gamma, lam)
    for sim in range(2):
        for t in range(steps):
            total, weight = 0.0, 1.0
            for j in range(t, steps):
                going = 1.0 - ended[j, sim]
                delta = rewards[j, sim] + gamma * values[j + 1, sim] * going - values[j, sim]
                total += weight * delta
                if not going:
                    break
                weight *= gamma * lam
            assert out[t, sim] == pytest.approx(total)


def test_adam_state_round_trips() -> None:
    params = [np.ones(3), np.zeros((2, 2))]
    opt = Adam(params, 0.1)
    opt.step(params, [np.ones(3), np.ones((2, 2))])
    again = Adam([p.copy() for p in params], 0.1)
    again.load(opt.state())
    assert again.t == 1
    np.testing.assert_array_equal(again.m[1], opt.m[1])


def test_ppo_update_moves_the_policy_toward_the_rewarded_action() -> None:
    """A one-step task: reward -(tanh(u) - 0.5)^2 whatever the input. Advantages from
    the sampled actions alone (no critic needed: the batch's returns are the rewards)."""
    rng = np.random.default_rng(4)
    actor = Mlp([(rng.normal(0, 0.1, (4, 2)), np.zeros(4)), (np.zeros((1, 4)), np.zeros(1))])
    log_std = np.log(np.array([0.5]))
    critic = Mlp.random([2, 8, 1], rng)
    cfg = PpoConfig(epochs=4, minibatch=256, lr_actor=0.02, weight_limit=4.0)
    opt_a, opt_c = Adam([*actor.params(), log_std], cfg.lr_actor), Adam(critic.params(), 1e-3)
    for _ in range(30):
        x = rng.normal(size=(512, 2))
        mean = actor.forward(x)[0]
        u = mean + np.exp(log_std) * rng.normal(size=mean.shape)
        reward = -((np.tanh(u[:, 0]) - 0.5) ** 2)
        batch = Batch(x, u, gaussian_logp(mean, log_std, u), reward - reward.mean(), reward)
        ppo_update(actor, log_std, critic, opt_a, opt_c, batch, cfg, rng)
    action = np.tanh(actor.forward(rng.normal(size=(100, 2)))[0])
    assert np.mean(np.abs(action - 0.5)) < 0.1  # from 0.5 at the start


def test_ppo_update_keeps_the_actor_within_the_weight_limit_and_warms_up_the_critic() -> None:
    rng = np.random.default_rng(5)
    actor = Mlp.random([3, 4, 2], rng)
    before = [a.copy() for a in actor.params()]
    log_std = np.zeros(2)
    critic = Mlp.random([3, 6, 1], rng)
    batch = _batch(rng, actor, log_std, 256)
    cfg = PpoConfig(minibatch=64, lr_actor=0.5, weight_limit=0.25)
    opt_a, opt_c = Adam([*actor.params(), log_std], cfg.lr_actor), Adam(critic.params(), 1e-2)
    loss0 = critic_loss_grads(critic, batch)[0]
    ppo_update(actor, log_std, critic, opt_a, opt_c, batch, cfg, rng, train_actor=False)
    assert all(np.array_equal(a, b) for a, b in zip(actor.params(), before, strict=True))
    assert critic_loss_grads(critic, batch)[0] < loss0
    ppo_update(actor, log_std, critic, opt_a, opt_c, batch, cfg, rng)
    assert max(np.abs(a).max() for a in actor.params()) <= 0.25
