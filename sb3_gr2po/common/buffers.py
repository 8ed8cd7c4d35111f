"""Rollout buffers that turn a group rollout into GR2PO's critic-free advantages."""

from __future__ import annotations

from collections.abc import Generator
from typing import NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import DictRolloutBuffer, RolloutBuffer
from stable_baselines3.common.type_aliases import PyTorchObs, TensorDict

from sb3_gr2po.common.advantages import (
    ADVANTAGE_ESTIMATORS,
    ESTIMATOR_NAMES,
    GROUPINGS,
    STATE_BASELINE_ESTIMATORS,
    AdvantageEstimator,
    GroupBy,
    discounted_returns,
    episode_ends_from_starts,
    group_moments,
    group_zscore,
    steps_into_episode,
    truncate,
    zscore_by_key,
)
from sb3_gr2po.common.group import LOCAL_GROUP, LocalGroup
from sb3_gr2po.common.validation import check_float

#: with ``return_lookahead``, the carried (untrained) rows are rows of their own rollout indices; a group
#: over several indices would mix them into the trained rows' statistics
LOOKAHEAD_NEEDS_INDEX_GROUPS = "return_lookahead > 0 needs group_by='rollout_index' (its carried rows would join other groups)"


class GroupRolloutBufferSamples(NamedTuple):
    """A minibatch: what the clipped surrogate of eq. (8) needs, and nothing of a critic."""

    observations: PyTorchObs
    actions: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor


class FlatRollout(NamedTuple):
    """The rollout as flat ``(n_steps * n_envs, ...)`` tensors, in the buffer's ``(t, i)`` row-major order."""

    observations: PyTorchObs
    actions: th.Tensor
    log_probs: th.Tensor
    advantages: th.Tensor


def index_observations(observations: PyTorchObs, index: th.Tensor | slice) -> PyTorchObs:
    """
    :param observations: a batch of observations, a tensor or a dict of tensors
    :param index: rows to take
    :return: those rows, in the same structure
    """
    if isinstance(observations, dict):
        return {key: obs[index] for key, obs in observations.items()}
    return observations[index]


def check_return_arguments(
    gamma: float, gae_lambda: float, normalize_eps: float, advantage_clip: float | None
) -> tuple[float, float, float, float | None]:
    """
    The checks of the return and advantage arguments (the buffer's and GR2PO's, which passes them on).

    :return: ``(gamma, gae_lambda, normalize_eps, advantage_clip)`` as Python floats
    :raises ValueError: naming the first bad argument and its allowed range
    """
    gamma_ = check_float("gamma", gamma, 0.0, 1.0, high_inclusive=True)
    lambda_ = check_float("gae_lambda", gae_lambda, 0.0, 1.0, high_inclusive=True)
    eps = check_float("normalize_eps", normalize_eps, 0.0, low_inclusive=False)  # delta of eq. (5)
    clip = check_float("advantage_clip", advantage_clip, 0.0, low_inclusive=False, allow_none=True)  # c of eq. (7)
    assert gamma_ is not None and lambda_ is not None and eps is not None
    return gamma_, lambda_, eps, clip


class GroupReturnRolloutBuffer(RolloutBuffer):
    """
    Rollout buffer of GR2PO: Monte-Carlo returns normalised per timestep across the group of envs.

    Fields keep SB3's names and the ``(n_steps, n_envs, ...)`` layout at all times (minibatches are
    drawn through flat *views*, the arrays are never reshaped in place):
    ``observations, actions, rewards, episode_starts, log_probs, returns, advantages``.
    After :meth:`compute_returns_and_advantage`, ``returns`` holds the masked, zero-tailed MC return
    ``G_t`` of eq. (3) whatever the estimator, and ``advantages`` holds exactly what the loss uses:
    the truncated group advantage of eq. (7). ``values`` is never written: there is no critic.

    :param buffer_size: rollout length ``T`` (``n_steps``): the rows each update trains on (the arrays
        hold ``T + return_lookahead`` rows)
    :param observation_space: observation space
    :param action_space: action space
    :param device: PyTorch device of the minibatches
    :param gae_lambda: λ of the ``"gae_group"`` estimator (unused by the others)
    :param gamma: discount factor γ
    :param n_envs: group size ``N``; at least 2 (the group statistics need a sample std)
    :param advantage_estimator: ``"return"`` (GR2PO, z-scored MC returns), ``"reward"`` (the paper's
        GRPO baseline, z-scored immediate rewards), ``"gae_group"`` (GAE with the group's mean return
        as a constant baseline, then z-scored) or ``"gae_group_index"`` (GAE with the per-index group
        mean return ``μ_t`` as ``V_t``, then z-scored: the other reading of the paper's GAE variant), or
        ``"gae_state"`` (not the paper's: GAE with the ``state_values`` given to
        :meth:`compute_returns_and_advantage` as ``V_t``)
    :param normalize_eps: ``δ`` added to the group std in eq. (5)
    :param advantage_clip: ``c`` of eq. (7); ``None`` disables the truncation
    :param group: where the rest of the group is: :data:`~sb3_gr2po.common.group.LOCAL_GROUP` (the
        default) when all ``n_envs`` are here; a distributed group (``sb3_gr2po.distributed``) when
        this buffer holds one process's share, then the group statistics are over every process's envs
        and ``n_envs`` may be 1 as long as the whole group has at least 2
    :param group_by: ``"rollout_index"`` (the paper: the group at index ``t`` is the envs' transitions at
        ``t``), ``"episode_step"`` (not the paper's method: the transitions at the same step within
        their episodes, over the whole rollout) or ``"rollout"`` (not the paper's method: the whole
        rollout is one group)
    :param return_lookahead: ``H``, in ``[0, buffer_size]``; 0 (the paper) trains on every transition of
        the rollout it was collected in. **Not the paper's method** when > 0: the arrays hold
        ``buffer_size + H`` rows, the update trains on the first ``buffer_size`` and the last ``H`` are
        carried to the front of the next rollout (:meth:`start_rollout`), to be trained on there once
        ``H`` more steps of rewards complete their returns. Every trained return then sums at least ``H``
        steps (or up to its episode's end) instead of the zero tail's 1 to ``T``; each transition is
        still trained on exactly once, a carried one with its behaviour policy's log-probability, one
        update old.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        gae_lambda: float = 0.95,
        gamma: float = 0.99,
        n_envs: int = 2,
        advantage_estimator: AdvantageEstimator = "return",
        normalize_eps: float = 1e-8,
        advantage_clip: float | None = 3.0,
        group: LocalGroup = LOCAL_GROUP,
        group_by: GroupBy = "rollout_index",
        return_lookahead: int = 0,
    ):
        gamma, gae_lambda, normalize_eps, advantage_clip = check_return_arguments(
            gamma, gae_lambda, normalize_eps, advantage_clip
        )
        if not 0 <= return_lookahead <= buffer_size:
            raise ValueError(f"return_lookahead must be in [0, n_steps={buffer_size}], got {return_lookahead}")
        self.trained_steps = buffer_size  # T: the rows every update trains on
        self.return_lookahead = return_lookahead
        #: the first row the current rollout collects (``H`` when rows were carried from the previous one, else 0)
        self.first_new_row = 0
        group_size = n_envs * group.world_size  # every process holds an equal share
        if group_size < 2:
            raise ValueError(f"n_envs (the group size N) must be >= 2 for the group statistics, got {group_size}")
        self.group = group
        if group_by not in GROUPINGS:
            raise ValueError(f"group_by must be one of {GROUPINGS}, got {group_by!r}")
        self.group_by = group_by
        if return_lookahead and group_by != "rollout_index":
            raise ValueError(LOOKAHEAD_NEEDS_INDEX_GROUPS)
        # steps into the episode of each env's last transition, carried from rollout to rollout
        self._steps_before = np.full(n_envs, -1, dtype=np.int64)
        if advantage_estimator not in ESTIMATOR_NAMES:
            raise ValueError(f"advantage_estimator must be one of {ESTIMATOR_NAMES}, got {advantage_estimator!r}")
        self.advantage_estimator = advantage_estimator
        self.normalize_eps = normalize_eps
        self.advantage_clip = advantage_clip
        self.return_std = np.zeros(buffer_size + return_lookahead, dtype=np.float64)
        self.return_mean = 0.0
        self.advantage_clip_fraction = 0.0
        self.baseline_explained_variance = float("nan")  # set when state values are given
        self._flat: FlatRollout | None = None
        rows = buffer_size + return_lookahead
        super().__init__(rows, observation_space, action_space, device, gae_lambda, gamma, n_envs)

    def reset(self) -> None:
        super().reset()
        self.first_new_row = 0
        self._flat = None

    def start_rollout(self) -> int:
        """
        Begin a rollout: after a complete one, with ``return_lookahead`` ``H > 0``, its last ``H`` rows
        (not yet trained on) move to the front; otherwise the buffer is emptied (:meth:`reset`).

        :return: how many steps per env the rollout must collect to fill the buffer
        """
        lookahead = self.return_lookahead
        if lookahead and self.full:
            for array in (*self._observation_arrays(), self.actions, self.rewards, self.episode_starts, self.log_probs):
                array[:lookahead] = array[self.trained_steps :]  # disjoint: H <= T
            self.pos, self.full, self.first_new_row, self._flat = lookahead, False, lookahead, None
        else:
            if self.pos:  # a rollout stopped part-way (by a callback): its steps were not counted
                self._steps_before[:] = -1
            self.reset()
        return self.buffer_size - self.pos

    def forget_episodes(self) -> None:
        """After the envs were reset: carry no rows into the next rollout and restart the step counts."""
        self.reset()
        self._steps_before[:] = -1

    def _observation_arrays(self) -> list[np.ndarray]:
        return [self.observations]

    def add(  # type: ignore[override]
        self,
        obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        episode_start: np.ndarray,
    ) -> None:
        """
        Store one vectorised transition. The old log-probabilities are not passed per step: the
        policy is fixed during a rollout, so they are computed in one batched pass at its end.

        :param obs: observations the actions were taken in, ``(n_envs, *obs_shape)``
        :param action: actions as sampled (before clipping to the Box bounds)
        :param reward: rewards ``r_t``
        :param episode_start: whether ``obs`` is the first of an episode
        """
        self._store_observation(obs)
        self.actions[self.pos] = action.reshape((self.n_envs, self.action_dim))
        self.rewards[self.pos] = reward
        self.episode_starts[self.pos] = episode_start
        self.pos += 1
        self.full = self.pos == self.buffer_size

    def _store_observation(self, obs: np.ndarray) -> None:
        self.observations[self.pos] = obs.reshape((self.n_envs, *self.obs_shape))

    def compute_returns_and_advantage(
        self, last_values: th.Tensor | None = None, dones: np.ndarray | None = None, state_values: np.ndarray | None = None
    ) -> None:
        """
        Fill ``returns`` (eq. 3) and ``advantages`` (eqs. 4, 5, 7) from the rewards and episode starts.

        ``last_values`` and ``dones`` are accepted for SB3 signature compatibility and ignored: the
        tail is zero (no bootstrap), so the last step's done flag changes nothing.

        :param state_values: **not the paper's method** (GR2PO's ``state_baseline`` option): ``(T, N)``
            predicted returns ``V(s_t)``, subtracted from the returns before the group statistics of
            eqs. (4)-(5); the ``"return"`` estimator only
        """
        del last_values, dones
        episode_ends = episode_ends_from_starts(self.episode_starts)
        returns = discounted_returns(self.rewards, episode_ends, self.gamma)
        if not np.all(np.abs(returns) <= np.finfo(self.returns.dtype).max):  # also False on NaN
            raise ValueError(
                f"the discounted returns (eq. 3) do not fit the buffer's {self.returns.dtype} (largest |G| "
                f"{np.nanmax(np.abs(returns)):.3g}): rescale the rewards, or lower gamma; no weight was changed"
            )
        self.returns[:] = returns
        returns = self.returns.astype(np.float64)  # the stored values: advantages and logs agree with the buffer
        return_moments = group_moments(returns, self.group)  # μ_t, σ_t of the returns over the whole group
        index_mean, self.return_std, _ = return_moments  # σ_t logged as train/return_std_mean, whatever the estimator
        self.return_mean = float(index_mean.mean())
        if state_values is not None:  # the state_baseline option, not the paper's method
            if self.advantage_estimator not in STATE_BASELINE_ESTIMATORS:
                allowed = tuple(STATE_BASELINE_ESTIMATORS)
                raise ValueError(f"state_values need advantage_estimator in {allowed}, got {self.advantage_estimator!r}")
            state_values = state_values.reshape(returns.shape)
            # 1 - Var(G - V) / Var(G): the share of the return's variance the baseline explains (logged)
            self.baseline_explained_variance = float(1.0 - np.var(returns - state_values) / max(float(np.var(returns)), 1e-12))
            signal = STATE_BASELINE_ESTIMATORS[self.advantage_estimator](
                self.rewards, episode_ends, returns, state_values, self.gamma, self.gae_lambda
            )
        elif self.advantage_estimator in ADVANTAGE_ESTIMATORS:
            signal = ADVANTAGE_ESTIMATORS[self.advantage_estimator](
                self.rewards, episode_ends, returns, index_mean, self.gamma, self.gae_lambda
            )
        else:
            raise ValueError(
                f"advantage_estimator={self.advantage_estimator!r} needs state_values (GR2PO(state_baseline=True))"
            )
        if self.group_by == "episode_step":  # an option, not the paper's grouping
            steps = steps_into_episode(self.episode_starts, self._steps_before)
            self._steps_before = steps[self.trained_steps - 1].copy()  # the row before the next rollout's first
            advantages = zscore_by_key(signal, steps, self.normalize_eps, self.group)
        elif self.group_by == "rollout":  # an option, not the paper's: one group of all T * N transitions
            advantages = zscore_by_key(signal, np.zeros(signal.shape, dtype=np.int64), self.normalize_eps, self.group)
        else:
            moments = return_moments if signal is returns else None
            advantages, _ = group_zscore(signal, self.normalize_eps, self.group, moments)  # eqs. (4)-(5)
        trained = self.trained_steps  # eq. (7), in place; the fraction logged is that of the rows trained now
        _, self.advantage_clip_fraction = truncate(advantages[:trained], self.advantage_clip)
        if trained < len(advantages):  # return_lookahead's carried rows, trained next update
            truncate(advantages[trained:], self.advantage_clip)
        self.advantages[:] = advantages
        if self._flat is not None:  # built for the log-prob pass: refresh its advantages, keep its observations
            size = self.buffer_size * self.n_envs
            self._flat = self._flat._replace(advantages=th.as_tensor(self.advantages.reshape(size), device=self.device))

    def _flat_observations(self) -> PyTorchObs:
        return self._observations_to_torch(self.observations)

    def _observations_to_torch(self, observations: np.ndarray) -> th.Tensor:
        flat = observations.reshape((self.buffer_size * self.n_envs, *observations.shape[2:]))
        # Float observations (MuJoCo's are float64) become float32 once per rollout, not per minibatch.
        dtype = th.float32 if np.issubdtype(flat.dtype, np.floating) else None
        return th.as_tensor(flat, dtype=dtype, device=self.device)

    def flat_tensors(self) -> FlatRollout:
        """
        The rollout as flat ``(n_steps * n_envs, ...)`` tensors, made once per rollout.

        On the CPU these share memory with the numpy fields (no copy).
        """
        if self._flat is None:
            size = self.buffer_size * self.n_envs
            actions = self.actions.reshape(size, self.action_dim)
            if isinstance(self.action_space, spaces.Discrete):
                actions_t = th.as_tensor(actions[:, 0], dtype=th.long, device=self.device)
            else:
                actions_t = th.as_tensor(actions, dtype=th.float32, device=self.device)
            self._flat = FlatRollout(
                observations=self._flat_observations(),
                actions=actions_t,
                log_probs=th.as_tensor(self.log_probs.reshape(size), device=self.device),
                advantages=th.as_tensor(self.advantages.reshape(size), device=self.device),
            )
        return self._flat

    def set_log_probs(self, log_probs: th.Tensor) -> None:
        """
        Store the behaviour policy's log-probabilities of the actions this rollout collected (rows
        from :attr:`first_new_row` on; carried rows keep those of the policy that collected them).

        :param log_probs: flat ``((buffer_size - first_new_row) * n_envs,)`` tensor, in :meth:`flat_tensors` order
        """
        self.log_probs[self.first_new_row :] = log_probs.detach().cpu().numpy().reshape(-1, self.n_envs)
        if self._flat is not None:
            self._flat = self._flat._replace(log_probs=th.as_tensor(self.log_probs.reshape(-1), device=self.device))

    def minibatch_order(self, size: int) -> np.ndarray:
        """
        The order in which one epoch visits the trained rows (a fresh permutation each call).

        :param size: ``n_steps * n_envs``
        """
        return np.random.permutation(size)

    def get(self, batch_size: int | None = None) -> Generator[GroupRolloutBufferSamples, None, None]:  # type: ignore[override]
        """
        Shuffled minibatches over the trained rows, the first ``n_steps`` (the last minibatch is smaller
        when ``batch_size`` does not divide ``n_steps * n_envs``).

        :param batch_size: minibatch size; ``None`` yields all trained rows at once
        """
        assert self.full, "the rollout buffer is not full"
        flat = self.flat_tensors()
        size = self.trained_steps * self.n_envs  # row-major (t, i): the first T rows lead the flat arrays
        batch_size = size if batch_size is None else batch_size
        indices = th.as_tensor(self.minibatch_order(size), device=self.device)
        for start in range(0, size, batch_size):
            batch = indices[start : start + batch_size]
            yield GroupRolloutBufferSamples(
                observations=index_observations(flat.observations, batch),
                actions=flat.actions[batch],
                old_log_prob=flat.log_probs[batch],
                advantages=flat.advantages[batch],
            )


class DictGroupReturnRolloutBuffer(GroupReturnRolloutBuffer, DictRolloutBuffer):  # type: ignore[misc]
    """
    :class:`GroupReturnRolloutBuffer` for ``Dict`` observation spaces (``MultiInputPolicy``).

    Same parameters and fields; ``observations`` is a dict of ``(n_steps, n_envs, ...)`` arrays.
    """

    observations: dict[str, np.ndarray]  # type: ignore[assignment]

    def _store_observation(self, obs: dict[str, np.ndarray]) -> None:  # type: ignore[override]
        for key, array in self.observations.items():
            array[self.pos] = obs[key].reshape((self.n_envs, *self.obs_shape[key]))

    def _observation_arrays(self) -> list[np.ndarray]:
        return list(self.observations.values())

    def _flat_observations(self) -> TensorDict:
        return {key: self._observations_to_torch(array) for key, array in self.observations.items()}
