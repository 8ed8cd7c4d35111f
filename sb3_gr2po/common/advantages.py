"""The advantage estimators of the GR2PO paper, as pure functions of a ``(T, N)`` rollout.

Every array here is laid out like SB3's rollout buffer: axis 0 is the rollout time index ``t``
(``T = n_steps``), axis 1 is the environment index ``i`` (``N = n_envs``, the *group*).
Equation numbers refer to ``gr2po-paper.tex``, section "Methodology".
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np

from sb3_gr2po.common.group import LOCAL_GROUP, LocalGroup

AdvantageEstimator = Literal["return", "reward", "gae_group", "gae_group_index", "gae_state"]
#: how the group of eqs. (4)-(5) is formed: by rollout index (the paper); by step within the episode,
#: or the whole rollout as one group (options, not the paper's method)
GroupBy = Literal["rollout_index", "episode_step", "rollout"]
GROUPINGS = ("rollout_index", "episode_step", "rollout")


def episode_ends_from_starts(episode_starts: np.ndarray) -> np.ndarray:
    """
    ``d_t`` of eq. (3): whether the episode ended (terminated *or* truncated) after transition ``t``.

    SB3 records ``episode_starts[t]`` = "a reset happened just before observation ``t``", so
    ``d_t = episode_starts[t + 1]``. The last row is the rollout boundary, where the zero tail
    ``G_T = 0`` makes ``d_{T-1}`` irrelevant; it is returned as 0.

    :param episode_starts: ``(T, N)`` episode-start flags of the rollout buffer
    :return: ``(T, N)`` float64 episode-end flags
    """
    episode_ends = np.zeros(episode_starts.shape, dtype=np.float64)
    episode_ends[:-1] = episode_starts[1:]
    return episode_ends


def discounted_returns(rewards: np.ndarray, episode_ends: np.ndarray, gamma: float) -> np.ndarray:
    """
    Monte-Carlo return by reverse accumulation, eq. (3): ``G_t = r_t + γ (1 - d_t) G_{t+1}``.

    The mask ``1 - d_t`` stops a reset episode's rewards leaking into the previous one; the tail
    is zero, ``G_T = 0`` (so ``G_{T-1} = r_{T-1}``): no value bootstrap at the rollout boundary.

    :param rewards: ``(T, N)`` rewards
    :param episode_ends: ``(T, N)`` episode-end flags ``d_t``
    :param gamma: discount factor
    :return: ``(T, N)`` float64 returns
    """
    continues = gamma * (1.0 - episode_ends)
    returns = np.empty(rewards.shape, dtype=np.float64)
    next_return = np.zeros(rewards.shape[1], dtype=np.float64)  # G_T = 0
    for t in range(rewards.shape[0] - 1, -1, -1):
        next_return = rewards[t] + continues[t] * next_return
        returns[t] = next_return
    return returns


def group_moments(values: np.ndarray, group: LocalGroup = LOCAL_GROUP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """
    The group statistics of eqs. (4)-(5) at every rollout index: the mean ``μ_t`` and the *sample*
    standard deviation ``σ_t`` (``ddof=1``) across the group's envs, and whether the group is flat
    (all ``x_t^(i)`` equal).

    Computed from per-index sums that add over processes (counts and sums, then the squared
    deviations from the group mean: two passes, as numpy's ``std``, so no cancellation), so a group
    spread over several processes gets the statistics one process holding it all would compute.

    :param values: ``(T, n)`` signal of this process's ``n`` envs
    :param group: where the rest of the group is (:data:`LOCAL_GROUP`: nowhere else)
    :return: ``μ_t``, ``σ_t`` and the flat-group flags, each ``(T,)``
    """
    values = values.astype(np.float64, copy=False)
    steps, n_envs = values.shape
    count_and_sum = group.sum(np.concatenate([np.full(steps, float(n_envs)), values.sum(axis=1)]))
    count, total = count_and_sum[:steps], count_and_sum[steps:]
    mean = total / count
    squared_deviations = group.sum(np.square(values - mean[:, None]).sum(axis=1))
    std = np.sqrt(squared_deviations / (count - 1))
    extremes = group.max(np.concatenate([values.max(axis=1), -values.min(axis=1)]))
    flat_group = extremes[:steps] == -extremes[steps:]
    return mean, std, flat_group


def group_zscore(
    values: np.ndarray,
    normalize_eps: float,
    group: LocalGroup = LOCAL_GROUP,
    moments: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """
    Per-timestep group normalisation, eqs. (4)-(5): ``(x_t - μ_t) / (σ_t + δ)`` across the N envs.

    ``σ_t`` is the *sample* standard deviation (``ddof=1``). A flat group (all ``x_t^(i)`` equal)
    gets exactly zero advantage, not the rounding residue of ``x - mean(x)``.

    :param values: ``(T, N)`` signal to normalise (returns, rewards or GAE advantages); with a
        distributed ``group``, this process's ``(T, n)`` share of it
    :param normalize_eps: ``δ``, added to ``σ_t``
    :param group: where the rest of the group is (:data:`LOCAL_GROUP`: nowhere else)
    :param moments: :func:`group_moments` of ``values``, when already computed
    :return: the ``(T, N)`` z-scores and the ``(T,)`` group standard deviations ``σ_t``
    """
    values = values.astype(np.float64, copy=False)
    mean, std, flat_group = moments if moments is not None else group_moments(values, group)
    zscores = (values - mean[:, None]) / (std[:, None] + normalize_eps)
    zscores[flat_group] = 0.0
    return zscores, std


def steps_into_episode(episode_starts: np.ndarray, steps_before: np.ndarray) -> np.ndarray:
    """
    How many steps into its episode each transition is (0 at an episode's first step).

    :param episode_starts: ``(T, N)`` episode-start flags of the rollout buffer
    :param steps_before: ``(N,)`` the step index, within its episode, of the transition before the
        rollout's first (``-1`` when unknown: the first step then counts as the episode's first)
    :return: ``(T, N)`` int64 step indices
    """
    steps = np.empty(episode_starts.shape, dtype=np.int64)
    previous = steps_before.astype(np.int64)
    for t in range(episode_starts.shape[0]):
        previous = np.where(episode_starts[t] > 0.5, 0, previous + 1)
        steps[t] = previous
    return steps


def zscore_by_key(values: np.ndarray, keys: np.ndarray, normalize_eps: float, group: LocalGroup = LOCAL_GROUP) -> np.ndarray:
    """
    Not the paper's method (the options ``group_by="episode_step"`` and ``"rollout"``): eqs. (4)-(5)
    with the group of a transition formed by every transition of the rollout (all envs, all rollout
    indices) with the same key, instead of by rollout index. With the step within the episode as the
    key (:func:`steps_into_episode`), as the time-indexed baselines of GPG and A-GRPO; with one key for
    all, the whole rollout is one group (PPO's advantage normalisation, per rollout). A key that only
    one transition of the group has, or a flat one, gets zero advantage.

    :param values: ``(T, n)`` signal (this process's share of the group)
    :param keys: ``(T, n)`` non-negative integer group keys
    :param normalize_eps: ``δ``
    :param group: where the rest of the group is
    :return: ``(T, n)`` z-scores
    """
    shape = keys.shape
    values = values.astype(np.float64, copy=False).ravel()
    # The arrays below have one slot per key: not one per step of the longest episode so far (an env without a time
    # limit would make them grow with training). In one process the keys are renumbered densely (the z-scores do not
    # depend on the numbering); across processes, which must number them alike, they count from the group's smallest,
    # so the arrays are as long as the keys' spread (long still when one env's episode far outlasts the others').
    if group.world_size == 1:
        _, dense = np.unique(keys, return_inverse=True)
        keys, n_keys = dense.ravel(), int(dense.max(initial=-1)) + 1
    else:
        negated_lowest, highest_key = group.max(np.array([-float(keys.min()), float(keys.max())]))
        keys = keys.ravel() - int(-negated_lowest)
        n_keys = int(highest_key + negated_lowest) + 1
    count = group.sum(np.bincount(keys, minlength=n_keys).astype(np.float64))
    mean = group.sum(np.bincount(keys, weights=values, minlength=n_keys)) / np.maximum(count, 1.0)
    squared = group.sum(np.bincount(keys, weights=np.square(values - mean[keys]), minlength=n_keys))
    with np.errstate(invalid="ignore", divide="ignore"):
        std = np.sqrt(squared / (count - 1.0))
    highest, lowest = np.full(n_keys, -np.inf), np.full(n_keys, np.inf)
    np.maximum.at(highest, keys, values)
    np.minimum.at(lowest, keys, values)
    extremes = group.max(np.concatenate([highest, -lowest]))
    comparable = (count >= 2) & (extremes[:n_keys] != -extremes[n_keys:])
    zscores = np.zeros_like(values)
    rows = comparable[keys]
    zscores[rows] = (values[rows] - mean[keys[rows]]) / (std[keys[rows]] + normalize_eps)
    return zscores.reshape(shape)


def gae_with_baseline(
    rewards: np.ndarray, episode_ends: np.ndarray, values: np.ndarray | float, gamma: float, gae_lambda: float
) -> np.ndarray:
    """
    GAE(λ) with a critic-free value estimate ``V_t`` (the paper's GAE variant, in either reading).

    ``δ_t = r_t + γ (1 - d_t) V_{t+1} - V_t``, ``A_t = δ_t + γ λ (1 - d_t) A_{t+1}``, with the same zero
    tail as eq. (3): at the rollout boundary ``V_T = 0`` and ``A_T = 0``.

    :param rewards: ``(T, N)`` rewards
    :param episode_ends: ``(T, N)`` episode-end flags ``d_t``
    :param values: ``V_t``, broadcastable to ``(T, N)``: a constant, or a ``(T, 1)`` column per index
    :param gamma: discount factor
    :param gae_lambda: GAE's λ
    :return: ``(T, N)`` float64 GAE advantages
    """
    values = np.broadcast_to(np.asarray(values, dtype=np.float64), rewards.shape)
    continues = 1.0 - episode_ends
    next_values = np.zeros(rewards.shape, dtype=np.float64)
    next_values[:-1] = values[1:]  # zero tail, no bootstrap
    deltas = rewards + gamma * continues * next_values - values
    advantages = np.empty(rewards.shape, dtype=np.float64)
    next_advantage = np.zeros(rewards.shape[1], dtype=np.float64)
    for t in range(rewards.shape[0] - 1, -1, -1):
        next_advantage = deltas[t] + gamma * gae_lambda * continues[t] * next_advantage
        advantages[t] = next_advantage
    return advantages


def truncate(advantages: np.ndarray, advantage_clip: float | None) -> tuple[np.ndarray, float]:
    """
    Advantage truncation, eq. (7): ``clip(Â, -c, c)``, in place.

    :param advantages: the z-scored advantages
    :param advantage_clip: ``c``; ``None`` leaves them as they are
    :return: the advantages and the fraction that was truncated
    """
    if advantage_clip is None:
        return advantages, 0.0
    fraction = float(np.mean(np.abs(advantages) > advantage_clip))
    np.clip(advantages, -advantage_clip, advantage_clip, out=advantages)
    return advantages, fraction


#: ``(rewards, episode_ends, returns, index_mean_returns, gamma, gae_lambda) -> signal`` that the
#: per-index z-score of eqs. (4)-(5) normalises; ``index_mean_returns`` is the ``(T,)`` group mean
#: ``μ_t`` of the MC returns at each rollout index (over the whole group). The MC return (GR2PO), the
#: immediate reward (the paper's GRPO baseline), or the paper's GAE variant in its two readings: GAE(λ)
#: with the rollout's mean return as one constant baseline (``gae_group``), or with the per-index group
#: mean ``μ_t`` as ``V_t`` (``gae_group_index``).
ADVANTAGE_ESTIMATORS: dict[str, Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float], np.ndarray]] = {
    "return": lambda rewards, episode_ends, returns, index_mean, gamma, gae_lambda: returns,
    "reward": lambda rewards, episode_ends, returns, index_mean, gamma, gae_lambda: rewards,
    "gae_group": lambda rewards, episode_ends, returns, index_mean, gamma, gae_lambda: gae_with_baseline(
        rewards, episode_ends, float(index_mean.mean()), gamma, gae_lambda
    ),
    "gae_group_index": lambda rewards, episode_ends, returns, index_mean, gamma, gae_lambda: gae_with_baseline(
        rewards, episode_ends, index_mean[:, None], gamma, gae_lambda
    ),
}

#: Not the paper's method (GR2PO's ``state_baseline`` option): ``(rewards, episode_ends, returns,
#: state_values, gamma, gae_lambda) -> signal`` with the fitted state baseline ``V(s_t)`` (``(T, N)``):
#: the return minus it (``return``), or GAE(λ) with it as ``V_t`` (``gae_state``, zero tail as above).
STATE_BASELINE_ESTIMATORS: dict[str, Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float], np.ndarray]] = {
    "return": lambda rewards, episode_ends, returns, state_values, gamma, gae_lambda: returns - state_values,
    "gae_state": lambda rewards, episode_ends, returns, state_values, gamma, gae_lambda: gae_with_baseline(
        rewards, episode_ends, state_values, gamma, gae_lambda
    ),
}
#: every ``advantage_estimator`` name
ESTIMATOR_NAMES = (*ADVANTAGE_ESTIMATORS, "gae_state")
