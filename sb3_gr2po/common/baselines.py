"""
A fitted state baseline for the Monte-Carlo return: **not the paper's method** (GR2PO's
``state_baseline=True`` option).

The paper's only baseline is the per-index group mean ``μ_t`` of eq. (4): the best predictor of the
return from the rollout index alone. When the group's episodes are out of phase, most of ``G_t - μ_t``
is the difference between the envs' *states* (``python -m sb3_gr2po.benchmark.advantage_variance``: on
Hopper-v5 the state predicts 84 % of the z-scored return on held-out envs), which no action at ``t``
caused. This regressor predicts ``G_t`` from the observation and the rollout index (the zero tail of
eq. 3 makes the return depend on how far the rollout's end is), so that the group statistics of
eqs. (4)-(5) are taken of what the state does not explain.

It is a critic trained on Monte-Carlo returns (no bootstrap, no TD): with it GR2PO is no longer
critic-free. To keep the baseline independent of the actions it scores, a rollout is scored with the
regressor as fitted on the *earlier* rollouts, and only then fitted on this one.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.running_mean_std import RunningMeanStd
from torch import nn


class StateBaseline(nn.Module):
    """
    ``V(s, t/T) ≈ G_t``: an MLP on the flat observation and the rollout index, fitted by MSE on
    standardised returns (SB3's :class:`~stable_baselines3.common.running_mean_std.RunningMeanStd` of
    all returns seen, saved with the weights as the module's extra state).

    :param observation_dim: size of the flat observation
    :param net_arch: hidden layer sizes
    :param learning_rate: Adam's learning rate
    """

    def __init__(self, observation_dim: int, net_arch: tuple[int, ...] = (64, 64), learning_rate: float = 1e-3):
        super().__init__()
        layers: list[nn.Module] = []
        size = observation_dim + 1  # + the rollout index t / T
        for hidden in net_arch:
            layers += [nn.Linear(size, hidden), nn.Tanh()]
            size = hidden
        layers.append(nn.Linear(size, 1))
        self.net = nn.Sequential(*layers)
        # epsilon=0: the statistics are exactly those of the returns seen (no pseudo-count of 1e-4)
        self.return_statistics = RunningMeanStd(epsilon=0.0, shape=())
        self.optimizer = th.optim.Adam(self.net.parameters(), lr=learning_rate)

    def get_extra_state(self) -> dict[str, float]:
        """The return statistics, in the state dict (plain floats, so SB3's ``weights_only`` load reads them)."""
        stats = self.return_statistics
        return {"mean": float(stats.mean), "var": float(stats.var), "count": float(stats.count)}

    def set_extra_state(self, state: dict[str, float]) -> None:
        stats = self.return_statistics
        stats.mean, stats.var = np.asarray(state["mean"], dtype=np.float64), np.asarray(state["var"], dtype=np.float64)
        stats.count = float(state["count"])

    @property
    def _return_std(self) -> float:
        return float(np.sqrt(max(float(self.return_statistics.var), 1e-8)))

    @staticmethod
    def features(observations: np.ndarray) -> th.Tensor:
        """
        :param observations: ``(T, N, *obs_shape)`` observations of a rollout
        :return: ``(T * N, obs_dim + 1)`` float32 inputs, row-major ``(t, i)``: the flat observation and ``t / T``
        """
        steps, n_envs = observations.shape[:2]
        flat = observations.reshape(steps, n_envs, -1).astype(np.float32, copy=False)
        index = np.broadcast_to((np.arange(steps, dtype=np.float32) / steps)[:, None, None], (steps, n_envs, 1))
        return th.as_tensor(np.concatenate([flat, index], axis=-1).reshape(steps * n_envs, -1))

    def predict(self, inputs: th.Tensor) -> np.ndarray:
        """
        :param inputs: :meth:`features` rows
        :return: ``(rows,)`` float64 predicted returns; zeros before the first :meth:`fit` (no earlier rollout to
            predict from: the untrained net's outputs would be noise subtracted from the returns)
        """
        if self.return_statistics.count == 0:
            return np.zeros(len(inputs))
        with th.no_grad():
            standardised = self.net(inputs).squeeze(-1).double().numpy()
        return standardised * self._return_std + float(self.return_statistics.mean)

    def fit(self, inputs: th.Tensor, returns: np.ndarray, batch_size: int, n_epochs: int) -> float:
        """
        ``n_epochs`` passes of shuffled minibatches of the MSE on standardised returns.

        :param inputs: :meth:`features` rows
        :param returns: ``(rows,)`` Monte-Carlo returns (eq. 3)
        :param batch_size: minibatch size
        :param n_epochs: passes over the rows
        :return: the last epoch's mean squared error (standardised units)
        """
        self.return_statistics.update(np.asarray(returns, dtype=np.float64).reshape(-1))
        standardised = (returns - float(self.return_statistics.mean)) / self._return_std
        targets = th.as_tensor(standardised, dtype=th.float32)
        losses: list[float] = []
        for _ in range(n_epochs):
            losses = []
            for rows in th.randperm(len(targets)).split(batch_size):
                loss = th.mean((self.net(inputs[rows]).squeeze(-1) - targets[rows]) ** 2)
                self.optimizer.zero_grad()
                loss.backward()
                self.optimizer.step()
                losses.append(loss.item())
        return float(np.mean(losses))
