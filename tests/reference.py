"""
Independent, deliberately naive reference of the paper's advantage math: plain Python loops over
every env and timestep, written from the equations (not from the package's vectorised code).
"""

from __future__ import annotations

import math


def reference_returns(rewards, episode_starts, gamma):
    """Eq. (3) with d_t = episode_starts[t+1] and a zero tail G_T = 0."""
    n_steps, n_envs = len(rewards), len(rewards[0])
    returns = [[0.0] * n_envs for _ in range(n_steps)]
    for i in range(n_envs):
        future = 0.0
        for t in reversed(range(n_steps)):
            ended_after_t = t + 1 < n_steps and episode_starts[t + 1][i] > 0.5
            if t == n_steps - 1 or ended_after_t:
                future = 0.0
            future = rewards[t][i] + gamma * future
            returns[t][i] = future
    return returns


def reference_zscores(values, eps):
    """Eqs. (4)-(5): per-timestep group mean and sample std across envs."""
    out = []
    for row in values:
        n = len(row)
        mean = sum(row) / n
        std = math.sqrt(sum((x - mean) ** 2 for x in row) / (n - 1))
        if max(row) == min(row):
            out.append([0.0] * n)
        else:
            out.append([(x - mean) / (std + eps) for x in row])
    return out


def reference_clip(values, c):
    """Eq. (7)."""
    return [[max(-c, min(c, x)) for x in row] for row in values]


def reference_gae_constant_baseline(rewards, episode_starts, gamma, lam):
    """GAE(λ) with V ≡ b = mean of all MC returns of the rollout, V(s_T) = 0 at the boundary."""
    returns = reference_returns(rewards, episode_starts, gamma)
    n_steps, n_envs = len(rewards), len(rewards[0])
    baseline = sum(sum(row) for row in returns) / (n_steps * n_envs)
    adv = [[0.0] * n_envs for _ in range(n_steps)]
    for i in range(n_envs):
        running = 0.0
        for t in reversed(range(n_steps)):
            ended = t + 1 < n_steps and episode_starts[t + 1][i] > 0.5
            next_value = 0.0 if (t == n_steps - 1 or ended) else baseline
            delta = rewards[t][i] + gamma * next_value - baseline
            running = delta + (0.0 if (t == n_steps - 1 or ended) else gamma * lam * running)
            adv[t][i] = running
    return adv


def reference_gae_index_baseline(rewards, episode_starts, gamma, lam):
    """GAE(λ) with V_t = μ_t, the mean over envs of the MC returns at index t; V_T = 0 at the boundary."""
    returns = reference_returns(rewards, episode_starts, gamma)
    n_steps, n_envs = len(rewards), len(rewards[0])
    mu = [sum(row) / n_envs for row in returns]
    adv = [[0.0] * n_envs for _ in range(n_steps)]
    for i in range(n_envs):
        running = 0.0
        for t in reversed(range(n_steps)):
            ended = t + 1 < n_steps and episode_starts[t + 1][i] > 0.5
            next_value = 0.0 if (t == n_steps - 1 or ended) else mu[t + 1]
            delta = rewards[t][i] + gamma * next_value - mu[t]
            running = delta + (0.0 if (t == n_steps - 1 or ended) else gamma * lam * running)
            adv[t][i] = running
    return adv


def reference_gaussian_update(policy, observations, actions, advantages, *, lr, n_epochs, clip_range, ent_coef, target_kl):
    """
    The paper's eq. (6)-(8) update written out with ``torch.distributions.Normal`` (not the package's
    closed forms): full-batch epochs of plain SGD on ``-mean(min(ρA, clip(ρ)A)) - β H̄``, with SB3's
    KL rule (stop before the step of an epoch whose k3 KL exceeds 1.5 target_kl).

    :return: the parameters after the update, and the KL of every epoch that was computed
    """
    import torch as th
    from torch.distributions import Normal

    params = dict(policy.named_parameters())

    def log_prob_entropy():
        mean = policy.action_net(policy.latent(observations))
        dist = Normal(mean, policy.log_std.exp().expand_as(mean))
        return dist.log_prob(actions).sum(-1), dist.entropy().sum(-1)

    with th.no_grad():
        old_log_prob, _ = log_prob_entropy()
    kls = []
    for _ in range(n_epochs):
        log_prob, entropy = log_prob_entropy()
        ratio = th.exp(log_prob - old_log_prob)
        surrogate = ratio * advantages
        if clip_range is not None:
            surrogate = th.min(surrogate, th.clamp(ratio, 1 - clip_range, 1 + clip_range) * advantages)
        action_dims = actions.shape[-1]
        loss = -surrogate.mean() - ent_coef * (entropy / action_dims).mean()
        kl = float(th.mean((ratio - 1) - (log_prob - old_log_prob)).detach())
        kls.append(kl)
        if target_kl is not None and kl > 1.5 * target_kl:
            break
        grads = th.autograd.grad(loss, list(params.values()))
        with th.no_grad():
            for param, grad in zip(params.values(), grads, strict=True):
                param -= lr * grad
    return {name: param.detach().clone() for name, param in params.items()}, kls
